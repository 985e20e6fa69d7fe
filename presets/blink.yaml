schema: mien/unit@1
name: blink
description: 'blink (FACS 45): lids shut and open'
times: [0.0, 0.1, 0.3]
interpolation: muscle
muscle:
  epsilon: 0.4
  sigma1: 0.2
  sigma2: 0.3
channels:
  eyelid_l: [0.0, 1.0, 0.0]
  eyelid_r: [0.0, 1.0, 0.0]
