schema: mien/unit@1
name: happy
description: 'happy (the paper''s fig. 4): mouth corners up, brows up'
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.07, 0.07]
  frontalis_inner_r: [0.0, 0.07, 0.07]
  frontalis_outer_l: [0.0, 0.1, 0.1]
  frontalis_outer_r: [0.0, 0.1, 0.1]
  zygomatic_major_l: [0.0, 0.3, 0.3]
  zygomatic_major_r: [0.0, 0.3, 0.3]
