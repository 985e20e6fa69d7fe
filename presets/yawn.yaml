schema: mien/unit@1
name: yawn
description: 'yawn, taught (the paper''s fig. 7): keys at 0.75, 1.25, 1.5, 2.25, 2.5 s'
times: [0.0, 0.75, 1.25, 1.5, 2.25, 2.5]
interpolation: [muscle, linear, linear, linear, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  eyelid_l: [0.0, 0.0, 1.0, 1.0, 1.0, 0.0]
  eyelid_r: [0.0, 0.0, 1.0, 1.0, 1.0, 0.0]
  jaw_open: [0.0, 0.4, 0.8, 0.95, 1.0, 0.0]
