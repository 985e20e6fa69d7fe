# Hand-placed MPEG-4 feature points of ICT-FaceKit's generic_neutral_mesh.obj (../shared/meshes/ict_facekit/):
# FDP id -> vertex index in the OBJ's own `v` order (0-based), the reference for tests/test_auto_landmarks.py.
# From the Multi-PIE 68-point landmark indices its README lists; points between two of them are the face vertex
# nearest their midpoint; points with no 68-point landmark follow SPEC section 3 as docs/head.md reads it
# (built-in head conventions carried over in eye separations, es = 3.5 to 3.6).
schema: mien/landmarks@1
units: cm
points:
  "2.1": 966  # 68-point 8
  "2.2": 5533  # 68-point 62
  "2.3": 5517  # 68-point 66
  "2.4": 6207  # 68-point 64
  "2.5": 5702  # 68-point 60
  "2.6": 6216  # 68-point 63
  "2.7": 5711  # 68-point 61
  "2.8": 6470  # 68-point 65
  "2.9": 5966  # 68-point 67
  "2.10": 968  # chin boss: front-most face vertex on the midline below 8.2
  "3.1": 4161  # face vertex nearest the midpoint of 68-points 43 and 44 (1.4 mm)
  "3.2": 1961  # face vertex nearest the midpoint of 68-points 37 and 38 (1.4 mm)
  "3.3": 3768  # face vertex nearest the midpoint of 68-points 46 and 47 (1.4 mm)
  "3.4": 1554  # face vertex nearest the midpoint of 68-points 40 and 41 (1.4 mm)
  "3.5": 21458  # front pole of the eyeball (largest z)
  "3.6": 23028  # front pole of the eyeball (largest z)
  "3.7": 3721  # 68-point 45
  "3.8": 1507  # 68-point 36
  "3.9": 3315  # lower edge of the lower lid: front-most face vertex 0.164 es below the pupil
  "3.10": 1095  # lower edge of the lower lid: front-most face vertex 0.164 es below the pupil
  "3.11": 3742  # 68-point 42
  "3.12": 1528  # 68-point 39
  "3.13": 3259  # upper lid crease: front-most face vertex 0.148 es above the pupil
  "3.14": 1039  # upper lid crease: front-most face vertex 0.148 es above the pupil
  "4.1": 3615  # 68-point 22
  "4.2": 1401  # 68-point 21
  "4.3": 4114  # 68-point 24
  "4.4": 1914  # 68-point 19
  "4.5": 2509  # 68-point 26
  "4.6": 268  # 68-point 17
  "5.1": 4408  # the built-in head's cheek point, carried over in eye separations
  "5.2": 2217  # the built-in head's cheek point, carried over in eye separations
  "5.3": 3416  # the built-in head's cheek point, carried over in eye separations
  "5.4": 1198  # the built-in head's cheek point, carried over in eye separations
  "8.1": 0  # 68-point 51
  "8.2": 5518  # 68-point 57
  "8.3": 6213  # 68-point 54
  "8.4": 5708  # 68-point 48
  "8.5": 6273  # face vertex nearest the midpoint of 68-points 52 and 53 (0.8 mm)
  "8.6": 5768  # face vertex nearest the midpoint of 68-points 49 and 50 (0.8 mm)
  "8.7": 6375  # face vertex nearest the midpoint of 68-points 55 and 56 (0.5 mm)
  "8.8": 5870  # face vertex nearest the midpoint of 68-points 58 and 59 (0.5 mm)
  "9.1": 3360  # 68-point 35
  "9.2": 1140  # 68-point 31
  "9.3": 4857  # 68-point 30
  "9.15": 1147  # 68-point 33
