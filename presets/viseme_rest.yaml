schema: mien/unit@1
name: viseme_rest
description: 'viseme rest: mouth closed, relaxed (silence)'
provenance:
  viseme: rest
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels: {}
