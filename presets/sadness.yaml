schema: mien/unit@1
name: sadness
description: 'sadness, FACS 1+4+15: inner brows up and together, lip corners down'
provenance:
  facs: 1D+4C+15D
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.2, 0.2]
  frontalis_inner_r: [0.0, 0.2, 0.2]
  corrugator_l: [0.0, 0.18, 0.18]
  corrugator_r: [0.0, 0.18, 0.18]
  procerus: [0.0, 0.15, 0.15]
  depressor_anguli_l: [0.0, 0.24, 0.24]
  depressor_anguli_r: [0.0, 0.24, 0.24]
