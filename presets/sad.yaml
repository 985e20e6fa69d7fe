schema: mien/unit@1
name: sad
description: 'sad (the paper''s fig. 5): brows drawn together, their inner ends up, lids half closed,
  nose sides tight, mouth corners down'
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  frontalis_inner_l: [0.0, 0.3, 0.3]
  frontalis_inner_r: [0.0, 0.3, 0.3]
  corrugator_l: [0.0, 0.2, 0.2]
  corrugator_r: [0.0, 0.2, 0.2]
  nasalis_l: [0.0, 0.1, 0.1]
  nasalis_r: [0.0, 0.1, 0.1]
  depressor_anguli_l: [0.0, 0.3, 0.3]
  depressor_anguli_r: [0.0, 0.3, 0.3]
  eyelid_l: [0.0, 0.25, 0.25]
  eyelid_r: [0.0, 0.25, 0.25]
