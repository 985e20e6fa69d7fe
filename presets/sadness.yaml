schema: mien/unit@1
name: sadness
description: 'sadness, FACS 1+4+15: inner brows up and together, lip corners down'
provenance:
  facs: 1E+4D+15E
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.25, 0.25]
  frontalis_inner_r: [0.0, 0.25, 0.25]
  corrugator_l: [0.0, 0.24, 0.24]
  corrugator_r: [0.0, 0.24, 0.24]
  procerus: [0.0, 0.2, 0.2]
  depressor_anguli_l: [0.0, 0.3, 0.3]
  depressor_anguli_r: [0.0, 0.3, 0.3]
