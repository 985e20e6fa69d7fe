schema: mien/unit@1
name: viseme_i
description: 'viseme I as in ''see'': teeth nearly together, lips spread wide'
provenance:
  viseme: I
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  zygomatic_major_l: [0.0, 0.08, 0.08]
  zygomatic_major_r: [0.0, 0.08, 0.08]
  risorius_l: [0.0, 0.25, 0.25]
  risorius_r: [0.0, 0.25, 0.25]
  jaw_open: [0.0, 0.1, 0.1]
