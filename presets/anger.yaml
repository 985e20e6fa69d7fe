schema: mien/unit@1
name: anger
description: 'anger, FACS 4+5+7+23: brows lowered, lids tight, lips pressed thin'
provenance:
  facs: 4E+5C+7C+23D
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.03, 0.03]
  frontalis_inner_r: [0.0, 0.03, 0.03]
  frontalis_outer_l: [0.0, 0.03, 0.03]
  frontalis_outer_r: [0.0, 0.03, 0.03]
  corrugator_l: [0.0, 0.3, 0.3]
  corrugator_r: [0.0, 0.3, 0.3]
  procerus: [0.0, 0.25, 0.25]
  orbicularis_oculi_l: [0.0, 0.24, 0.24]
  orbicularis_oculi_r: [0.0, 0.24, 0.24]
  orbicularis_oris: [0.0, 0.36, 0.36]
