schema: mien/unit@1
name: viseme_e
description: 'viseme E as in ''bed'': jaw half open, lips spread'
provenance:
  viseme: E
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  zygomatic_major_l: [0.0, 0.05, 0.05]
  zygomatic_major_r: [0.0, 0.05, 0.05]
  risorius_l: [0.0, 0.15, 0.15]
  risorius_r: [0.0, 0.15, 0.15]
  jaw_open: [0.0, 0.25, 0.25]
