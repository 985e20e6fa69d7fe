schema: mien/unit@1
name: viseme_mbp
description: 'viseme M/B/P: lips pressed together'
provenance:
  viseme: MBP
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  mentalis_l: [0.0, 0.1, 0.1]
  mentalis_r: [0.0, 0.1, 0.1]
  orbicularis_oris: [0.0, 0.3, 0.3]
  jaw_open: [0.0, -0.05, -0.05]
