schema: mien/unit@1
name: disgust
description: 'disgust, FACS 9+15+16: nose wrinkled, lip corners and lower lip down'
provenance:
  facs: 9D+15C+16A
times: [0.0, 0.5, 1.0]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  procerus: [0.0, 0.08, 0.08]
  nasalis_l: [0.0, 0.12, 0.12]
  nasalis_r: [0.0, 0.12, 0.12]
  levator_labii_nasi_l: [0.0, 0.24, 0.24]
  levator_labii_nasi_r: [0.0, 0.24, 0.24]
  depressor_anguli_l: [0.0, 0.18, 0.18]
  depressor_anguli_r: [0.0, 0.18, 0.18]
  depressor_labii_l: [0.0, 0.06, 0.06]
  depressor_labii_r: [0.0, 0.06, 0.06]
  jaw_open: [0.0, 0.01, 0.01]
