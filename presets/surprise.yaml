schema: mien/unit@1
name: surprise
description: 'surprise, FACS 1+2+5+26: brows up, eyes wide, jaw dropped'
provenance:
  facs: 1E+2E+5E+26D
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.3, 0.3]
  frontalis_inner_r: [0.0, 0.3, 0.3]
  frontalis_outer_l: [0.0, 0.3, 0.3]
  frontalis_outer_r: [0.0, 0.3, 0.3]
  jaw_open: [0.0, 0.36, 0.36]
