schema: mien/unit@1
name: viseme_a
description: 'viseme A as in ''father'': jaw wide open'
provenance:
  viseme: A
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  depressor_labii_l: [0.0, 0.05, 0.05]
  depressor_labii_r: [0.0, 0.05, 0.05]
  jaw_open: [0.0, 0.7, 0.7]
