schema: mien/unit@1
name: viseme_fv
description: 'viseme F/V: lower lip under the upper teeth'
provenance:
  viseme: FV
times: [0.0, 0.12, 0.2]
interpolation: [muscle, linear]
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  levator_labii_l: [0.0, 0.12, 0.12]
  levator_labii_r: [0.0, 0.12, 0.12]
  mentalis_l: [0.0, 0.25, 0.25]
  mentalis_r: [0.0, 0.25, 0.25]
  jaw_open: [0.0, 0.06, 0.06]
