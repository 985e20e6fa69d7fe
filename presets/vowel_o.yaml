schema: mien/unit@1
name: vowel_o
description: 'vowel O (the paper''s fig. 6): jaw open, lips rounded'
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  orbicularis_oris: [0.0, 1.0, 1.0]
  jaw_open: [0.0, 0.5, 0.5]
