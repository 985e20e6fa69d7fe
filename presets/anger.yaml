schema: mien/unit@1
name: anger
description: 'anger, FACS 4+5+7+23: brows lowered, lids tight, lips pressed thin'
provenance:
  facs: 4E+5D+7E+23E
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.04, 0.04]
  frontalis_inner_r: [0.0, 0.04, 0.04]
  frontalis_outer_l: [0.0, 0.04, 0.04]
  frontalis_outer_r: [0.0, 0.04, 0.04]
  corrugator_l: [0.0, 0.3, 0.3]
  corrugator_r: [0.0, 0.3, 0.3]
  procerus: [0.0, 0.25, 0.25]
  eyelid_l: [0.0, 0.06, 0.06]
  eyelid_r: [0.0, 0.06, 0.06]
  orbicularis_oculi_l: [0.0, 0.4, 0.4]
  orbicularis_oculi_r: [0.0, 0.4, 0.4]
  orbicularis_oris: [0.0, 0.45, 0.45]
