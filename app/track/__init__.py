"""Performance capture (``mien track``, the studio's Track panel): a face video becomes a motion unit.

:mod:`.stream` runs MediaPipe Face Mesh over the frames in one long-lived worker process (the landmarks
environment, :mod:`app.landmarks.worker` ``--stream``) and reads its binary records as they come;
:mod:`.layout` turns Face Mesh's 478 landmarks into the feature points, stable points and lid points the
solver needs; :mod:`.pipeline` filters, fits the pose, picks the neutral, retargets and solves
(the maths is :mod:`facecore.track`), and builds the unit.
"""
