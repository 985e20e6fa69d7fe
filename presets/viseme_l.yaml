schema: mien/unit@1
name: viseme_l
description: 'viseme L: mouth open, tongue tip up at the palate'
provenance:
  viseme: L
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  jaw_open: [0.0, 0.3, 0.3]
  tongue_raise: [0.0, 1.0, 1.0]
