schema: mien/unit@1
name: viseme_u
description: 'viseme U as in ''boot'': lips rounded and pushed forward'
provenance:
  viseme: U
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  orbicularis_oris: [0.0, 1.0, 1.0]
  jaw_open: [0.0, 0.25, 0.25]
