"""``mien rig`` without a complete landmarks file: detect the feature points, let the file's points override
them, optionally write the points used, and rig."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from facecore.errors import MienError

#: Parts never drawn for the detector: a production head's transparent helper shells (eye occlusion, tear
#: line, lacrimal fluid, eye blend) drawn opaque would cover the eyes, and eyelashes drawn in skin colour
#: hide the lid margins.
HIDDEN_PARTS = ("shell", "eyelashes")


def needs_detection(points: dict[str, Any]) -> bool:
    """Whether a landmarks file's points leave a required point to the detector."""
    from facecore.template import REQUIRED

    return any(k not in points for k in REQUIRED)


def _load(mesh_path: str) -> tuple[Any, Any, Any, Any, list[str]]:
    """(positions, triangles, surface or None, render labels or None, warnings) of a mesh file."""
    from facecore import meshio
    from facecore.face import PARTS

    load_data = getattr(meshio, "load_mesh_data", None)
    if load_data is None:  # a reader without surfaces
        verts, faces = meshio.load_mesh(mesh_path)
        return verts, faces, None, None, []
    data = load_data(mesh_path)
    surface = getattr(data, "surface", None)
    labels = None
    if surface is not None and hasattr(meshio, "name_labels"):
        named = meshio.name_labels(len(data.positions), data.triangles, surface)
        labels = np.where(named >= 0, named, 0).astype(np.int16)
        labels[~np.isin(labels, np.arange(len(PARTS)))] = 0
    return data.positions, data.triangles, surface, labels, list(getattr(data, "warnings", []))


def rig_detected(mesh_path: str, landmarks_path: str | None, *, name: str | None = None,
                 save: str | None = None, warnings: list[str] | None = None, report: list[str] | None = None
                 ) -> Any:
    """The face ``mien rig`` writes when the feature points are found automatically.

    ``landmarks_path`` (optional): points in it override the detected ones (units and parts are used as
    given). ``save``: write the points used there (``mien/landmarks@1``). ``report``: one line per point
    placed by the detector is appended.
    """
    from facecore import meshio
    from facecore.face import PARTS

    from .auto import Detection, find_landmarks, save_landmarks
    from .detect import DetectorMissing

    verts, faces, surface, labels, warns = _load(mesh_path)
    if warnings is not None:
        warnings.extend(warns)
    given: dict[str, Any] = {}
    units = None
    parts: dict[str, int] = {}
    if landmarks_path is not None:
        given, units, parts = meshio.read_landmarks(landmarks_path)
    if needs_detection(given):
        tri = faces
        if labels is not None:
            hidden = np.isin(labels, [PARTS.index(p) for p in HIDDEN_PARTS if p in PARTS])
            tri = faces[~hidden[faces].all(axis=1)]
        try:
            det = find_landmarks(verts, tri, mesh=mesh_path, labels=labels)
        except MienError as e:
            if landmarks_path is None:
                raise
            # The file lacks points and the detector could not give them: say both, in one line.
            from facecore.template import missing_required

            how = "and " if isinstance(e, DetectorMissing) else "and detecting them failed: "
            raise MienError(f"{landmarks_path}: missing feature points {', '.join(missing_required(given))} "
                            f"{how}{e}") from None
    else:
        det = Detection({}, {}, {}, "")
    points: dict[str, Any] = {**det.points, **given}
    source = {**det.source, **{k: f"from {landmarks_path}" for k in given}}
    if save:
        save_landmarks(save, Detection(points, {}, source, det.orientation), units)
    if report is not None and det.points:
        n_given = sum(1 for k in given if k in det.points)
        report.append(f"{len(det.points)} feature points detected ({det.orientation})"
                      + (f", {n_given} replaced by {landmarks_path}" if n_given else ""))
    where = landmarks_path if landmarks_path is not None else f"{mesh_path} (detected feature points)"
    kwargs: dict[str, Any] = {"surface": surface} if surface is not None else {}
    try:
        return meshio.rig_arrays(verts, faces, points, units=units, parts=parts, where=where,
                                 name=name or os.path.splitext(os.path.basename(mesh_path))[0], mesh=mesh_path,
                                 **kwargs)
    except MienError as e:
        if landmarks_path is None and not save:
            raise MienError(f"{e}; write the detected points with --save-landmarks FILE to check them") from None
        raise
