schema: mien/unit@1
name: happiness
description: 'happiness, FACS 6+12: cheeks raised, lip corners pulled up'
provenance:
  facs: 6C+12D
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  zygomatic_major_l: [0.0, 0.24, 0.24]
  zygomatic_major_r: [0.0, 0.24, 0.24]
  eyelid_l: [0.0, 0.09, 0.09]
  eyelid_r: [0.0, 0.09, 0.09]
  orbicularis_oculi_l: [0.0, 0.36, 0.36]
  orbicularis_oculi_r: [0.0, 0.36, 0.36]
