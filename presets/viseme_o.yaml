schema: mien/unit@1
name: viseme_o
description: 'viseme O as in ''go'': jaw open, lips rounded'
provenance:
  viseme: O
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  orbicularis_oris: [0.0, 0.9, 0.9]
  jaw_open: [0.0, 0.45, 0.45]
