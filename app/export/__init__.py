"""Interchange with other tools: glTF 2.0 (morph targets + animation), CSV, and MPEG-4 FAP files.

``gltf``: :func:`~app.export.gltf.write_gltf` and the reader the tests check it with;
``csv``: :func:`~app.export.csv.write_csv` / :func:`~app.export.csv.read_csv`; the FAP format itself is
pure and lives in :mod:`facecore.fap`.
"""
