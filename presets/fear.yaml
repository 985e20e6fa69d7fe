schema: mien/unit@1
name: fear
description: 'fear, FACS 1+2+4+5+7+20+26: brows up and drawn, lips stretched'
provenance:
  facs: 1E+2C+4D+5E+7B+20E+26C
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.3, 0.3]
  frontalis_inner_r: [0.0, 0.3, 0.3]
  frontalis_outer_l: [0.0, 0.2, 0.2]
  frontalis_outer_r: [0.0, 0.2, 0.2]
  corrugator_l: [0.0, 0.24, 0.24]
  corrugator_r: [0.0, 0.24, 0.24]
  procerus: [0.0, 0.2, 0.2]
  risorius_l: [0.0, 0.3, 0.3]
  risorius_r: [0.0, 0.3, 0.3]
  orbicularis_oculi_l: [0.0, 0.16, 0.16]
  orbicularis_oculi_r: [0.0, 0.16, 0.16]
  jaw_open: [0.0, 0.27, 0.27]
