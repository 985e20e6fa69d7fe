schema: mien/unit@1
name: bittersweet
description: 'bittersweet (悲喜交加): ADD(happy, sad), the paper''s composite'
provenance:
  add: [happy, sad]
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
  corrugator_l: [0.0, 0.3, 0.3]
  corrugator_r: [0.0, 0.3, 0.3]
  nasalis_l: [0.0, 0.1, 0.1]
  nasalis_r: [0.0, 0.1, 0.1]
  zygomatic_major_l: [0.0, 0.3, 0.3]
  zygomatic_major_r: [0.0, 0.3, 0.3]
  depressor_anguli_l: [0.0, 0.3, 0.3]
  depressor_anguli_r: [0.0, 0.3, 0.3]
  eyelid_l: [0.0, 0.25, 0.25]
  eyelid_r: [0.0, 0.25, 0.25]
