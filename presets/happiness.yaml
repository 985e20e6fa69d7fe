schema: mien/unit@1
name: happiness
description: 'happiness, FACS 6+12: cheeks raised, lip corners pulled up'
provenance:
  facs: 6E+12E
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  zygomatic_major_l: [0.0, 0.3, 0.3]
  zygomatic_major_r: [0.0, 0.3, 0.3]
  eyelid_l: [0.0, 0.15, 0.15]
  eyelid_r: [0.0, 0.15, 0.15]
  orbicularis_oculi_l: [0.0, 0.6, 0.6]
  orbicularis_oculi_r: [0.0, 0.6, 0.6]
