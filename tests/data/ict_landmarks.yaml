# FDP feature points of ICT-FaceKit's generic_neutral_mesh.obj (../shared/meshes/ict_facekit/), for
# `mien rig`: vertex indices are the OBJ's own `v` order (0-based), from the Multi-PIE 68-point landmark
# indices its README lists; [x, y, z] points (cm) are snapped to the nearest vertex. The cheeks (5.x) have
# no 68-point landmark: they are the built-in head's, carried over in face-frame units (es, eh).
# The pupils 3.5 / 3.6 are the centroid of each eye's iris material (M_IrisLeft / M_IrisRight), snapped to
# the nearest iris vertex. Parts (sclera, iris, teeth, gums, eyelashes, helper shells) come from the
# material names (docs/head.md, "Parts from names"); nothing here overrides them.
schema: mien/landmarks@1
units: cm
points:
  "2.1": 966  # 68-point 8
  "2.2": 5533  # 68-point 62
  "2.3": 5517  # 68-point 66
  "3.1": [3.3252, 3.9054, 9.4470]  # between 68-point 43 and 44
  "3.2": [-3.3252, 3.9054, 9.4470]  # between 68-point 37 and 38
  "3.3": [3.2926, 3.0782, 9.3213]  # between 68-point 46 and 47
  "3.4": [-3.2926, 3.0782, 9.3213]  # between 68-point 40 and 41
  "3.5": [3.1970, 3.6144, 8.4513]  # pupil centre: the centroid of M_IrisLeft's 800 vertices
  "3.6": [-3.1970, 3.6144, 8.4513]  # pupil centre: the centroid of M_IrisRight's 800 vertices
  "3.7": 3721  # 68-point 45
  "3.8": 1507  # 68-point 36
  "3.11": 3742  # 68-point 42
  "3.12": 1528  # 68-point 39
  "4.1": 3615  # 68-point 22
  "4.2": 1401  # 68-point 21
  "4.3": 4114  # 68-point 24
  "4.4": 1914  # 68-point 19
  "4.5": 2509  # 68-point 26
  "4.6": 268  # 68-point 17
  "5.1": [4.0485, 0.1512, 10.1039]  # the built-in head's, in face-frame units
  "5.2": [-4.0485, 0.1512, 10.1039]  # the built-in head's, in face-frame units
  "5.3": [4.9302, 2.2846, 9.5336]  # the built-in head's, in face-frame units
  "5.4": [-4.9302, 2.2846, 9.5336]  # the built-in head's, in face-frame units
  "8.1": 0  # 68-point 51
  "8.2": 5518  # 68-point 57
  "8.3": 6213  # 68-point 54
  "8.4": 5708  # 68-point 48
  "8.5": [1.2151, -2.5996, 11.4752]  # between 68-point 52 and 53
  "8.6": [-1.2151, -2.5996, 11.4752]  # between 68-point 49 and 50
  "8.7": [1.4176, -4.1794, 11.1435]  # between 68-point 55 and 56
  "8.8": [-1.4176, -4.1794, 11.1435]  # between 68-point 58 and 59
  "9.1": 3360  # 68-point 35
  "9.2": 1140  # 68-point 31
  "9.3": 4857  # 68-point 30
  "9.15": 1147  # 68-point 33
