"""The studio's file actions: open, save, export, new, autosave and recovery, and the prompt before
unsaved work is lost. The shell's menus and shortcuts and the panels (the library opens a unit) call these
alike; none of them draws anything, and a bad file is a message in the studio, never a crash.

Saves are atomic (through :func:`facecore.yamlio.atomic_write_text`). The document is autosaved to the
user's data folder while it has unsaved changes; the autosave is removed on a clean exit, so finding one
at start means the last session crashed, and the shell offers :func:`recover`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from imgui_bundle import hello_imgui

from facecore.errors import MienError
from facecore.face import Face
from facecore.yamlio import atomic_write_text, dump_yaml, load_document

from . import paths, scene
from .document import Document
from .files import document_from_doc, document_motion, document_to_doc, from_unit, load_studio, save_document
from .state import Popup, StudioState, load_face

AUTOSAVE_SECONDS = 20.0


# ------------------------------------------------------------------------------------------------ files


def open_path(st: StudioState, path: str | os.PathLike[str]) -> bool:
    """Open a studio document or a unit file (its frames become keys); a bad file is a message."""
    p = Path(path).expanduser()
    try:
        doc = read_any(p, st.face, st.doc.face_path)
    except MienError as e:
        st.error(str(e))
        return False
    except OSError as e:
        st.error(f"{p}: cannot read ({e.strerror})")
        return False
    replace_document(st, doc)
    st.recent = paths.add_recent(p) if doc.path else st.recent
    st.say(f"opened {p}")
    return True


def check_file(p: Path) -> None:
    """Read a document or unit the studio was asked to open, without a face or a window: a bad file is
    one line naming it before any window opens (and without a display, instead of the display error)."""
    from facecore.units import load_unit
    from facecore.yamlio import load_yaml_text, read_file_bytes

    raw = load_yaml_text(read_file_bytes(p), p)
    schema = raw.get("schema", "") if isinstance(raw, dict) else ""
    if isinstance(schema, str) and schema.startswith("mien/unit@"):
        load_unit(p)
    else:
        load_studio(p)


def read_any(p: Path, face: Face | None = None, face_path: str | None = None) -> Document:
    """A document from a ``mien/studio`` file, or a new one keyed from a ``mien/unit`` file.

    ``face`` / ``face_path``: the face already loaded and where from; reused when the file names the same
    face (None: the built-in head), so opening a file does not rebuild the head."""
    from facecore.units import load_unit
    from facecore.yamlio import load_yaml_text, read_file_bytes

    raw = load_yaml_text(read_file_bytes(p), p)
    schema = raw.get("schema", "") if isinstance(raw, dict) else ""
    if isinstance(schema, str) and schema.startswith("mien/unit@"):
        doc = from_unit(load_unit(p), face=None)
        doc.path = None  # a unit is imported; saving writes a studio document
    else:
        doc = load_studio(p)
        doc.path = p
    wanted = doc.face_path
    if wanted is not None and not Path(wanted).is_absolute():
        # A face named relative to the document: look beside the document first.
        beside = p.parent / wanted
        if beside.exists():
            wanted = str(beside)
    doc.attach_face(face if face is not None and wanted == face_path else load_face(wanted), wanted)
    return doc


def replace_document(st: StudioState, doc: Document) -> None:
    """Make ``doc`` the studio's document: playhead at 0, selections cleared, GL rebuilt for a new face."""
    face_changed = doc.face is not st.face
    st.doc = doc
    st.selected_keys.clear()
    st.selected_clip = None
    st.play.playing = False
    st.set_time(0.0)
    st.teach.residual = {}
    st.needs_redraw = True
    if face_changed:
        scene.rebuild_renderer(st)
        if st.library is not None:
            st.library.invalidate()


def new_document(st: StudioState) -> None:
    replace_document(st, Document(st.face, None))
    st.say("new document")


def save(st: StudioState, path: str | os.PathLike[str] | None = None) -> bool:
    """Save to ``path`` (default: where the document lives; without one, ask in a Save as popup)."""
    target = Path(path).expanduser() if path else st.doc.path
    if target is None:
        st.popups.append(Popup("save_as", path_input=str(Path.cwd() / f"{st.doc.name}.mien.yaml")))
        return False
    if target.suffix not in (".yaml", ".yml"):
        target = target.with_name(target.name + ".mien.yaml")
    try:
        save_document(st.doc, target)
    except (OSError, MienError) as e:
        st.error(f"{target}: cannot save ({getattr(e, 'strerror', None) or e})")
        return False
    st.recent = paths.add_recent(target)
    remove_autosave()
    st.say(f"saved {target}")
    return True


def export(st: StudioState, path: str | os.PathLike[str]) -> bool:
    """Export the motion by the file's suffix: ``.glb`` / ``.gltf`` (the skinned character: joints, muscle
    morph targets and their animation),
    ``.csv`` (times and the 39 controls), ``.png`` (the viewport as shown). Errors are messages."""
    target = Path(path).expanduser()
    suffix = target.suffix.lower()
    try:
        if suffix in (".glb", ".gltf"):
            from app.export.skinned import write_skinned

            times, values = document_motion(st.doc)
            res = write_skinned(target, st.face, times - min(float(times[0]), 0.0), values, name=st.doc.name)
            extra = (f" (skinned: {res.skeleton.n_joints} joints, skinning error {res.max_error * 1000:.2f} mm; "
                     f"`mien export --baked` writes the exact bake)")
        elif suffix == ".csv":
            from app.export.csv import write_csv

            write_csv(target, *document_motion(st.doc))
            extra = ""
        elif suffix == ".png":
            from app.render.output import write_png

            write_png(target, scene.viewport_image(st))
            extra = ""
        else:
            raise MienError(f"{target}: export to .glb, .gltf, .csv or .png (got {suffix or 'no suffix'!r})")
    except (MienError, OSError, ValueError) as e:
        st.error(f"export: {getattr(e, 'strerror', None) or e}")
        return False
    st.say(f"exported {target}{extra}")
    return True


def guard_unsaved(st: StudioState, then: str) -> None:
    """Run ``then`` ("new", "open:<path>", "open_dialog", "open_mesh_dialog", "open_mesh:<path>", "quit") now,
    or after asking about unsaved work."""
    if st.doc.dirty:
        st.popups.append(Popup("unsaved", f"'{st.doc.name}' has unsaved changes.", then=then))
    else:
        do_then(st, then)


def do_then(st: StudioState, then: str) -> None:
    if then == "new":
        new_document(st)
    elif then.startswith("open:"):
        open_path(st, then[5:])
    elif then == "open_dialog":
        st.popups.append(Popup("open", path_input=st.open_path_default()))
    elif then == "open_mesh_dialog":
        st.popups.append(Popup("open_mesh", path_input=st.rig.mesh_path or st.open_path_default()))
    elif then.startswith("open_mesh:"):
        open_mesh(st, then[10:], st.rig.landmarks_input or None)
    elif then == "quit":
        st.exit_confirmed = True
        remove_autosave()
        hello_imgui.get_runner_params().app_shall_exit = True


# --------------------------------------------------------------------------------------------- rig mode


def open_mesh(st: StudioState, path: str | os.PathLike[str], landmarks: str | os.PathLike[str] | None = None
              ) -> bool:
    """Rig mode: load a head mesh (OBJ, PLY, GLB, ...) and rig it from its feature points, which come from
    ``landmarks`` (a ``mien/landmarks@1`` file) when it has every required point, else from the detector
    (its points overridden by the file's). The fresh face becomes a new document's face, so the sliders try
    it out at once. Without a detector, or when detection fails, the mesh stays loaded and
    ``st.rig.message`` says in one line what is missing (the panel shows it, and a landmarks file named
    there rigs it). A bad file is a message, never a crash."""
    from facecore import meshio

    p = Path(path).expanduser()
    rig = st.rig
    try:
        data = meshio.load_mesh_data(p)
    except MienError as e:
        st.error(str(e))
        return False
    rig.mesh_path, rig.positions, rig.triangles, rig.surface = str(p), data.positions, data.triangles, data.surface
    rig.face, rig.point, rig.dragging, rig.drag_vertex, rig.marker_cache = None, None, None, None, None
    rig.landmarks_input = str(landmarks) if landmarks else rig.landmarks_input
    try:
        points, units, parts, source = _feature_points(p, landmarks)
    except MienError as e:
        rig.message = str(e)
        rig.active = False
        st.say(f"opened {p}: {rig.message}")
        return False
    rig.raw_points, rig.units, rig.parts, rig.source = points, units, parts, source
    try:
        face = rig_face(st, {k: v for k, v in points.items()})
    except MienError as e:
        rig.message = str(e)
        st.say(f"opened {p}: {rig.message}")
        return False
    rig.message = ""
    replace_document(st, Document(face, None, name=p.stem))
    rig.active = True
    st.view.show_muscles = True
    st.needs_redraw = True
    st.say(f"rigged {p.name}: {face.n_vertices} vertices, {len(face.landmarks)} feature points {source} "
           f"(refit {rig.refit_ms:.0f} ms)")
    return True


def _feature_points(mesh: Path, landmarks: str | os.PathLike[str] | None
                    ) -> tuple[dict[str, object], str | None, dict[str, int], str]:
    """(points, units, parts, where they came from) for ``mesh``: the landmarks file's when complete, else
    the detector's with the file's on top. Raises :class:`MienError` with one line saying what is
    missing."""
    from facecore import meshio

    given: dict[str, object] = {}
    units: str | None = None
    parts: dict[str, int] = {}
    if landmarks:
        given, units, parts = meshio.read_landmarks(Path(landmarks).expanduser())  # type: ignore[assignment]
        from app.landmarks.rigging import needs_detection

        if not needs_detection(given):
            return given, units, parts, f"from {Path(landmarks).name}"
    from app.landmarks.detect import DetectorMissing, backend

    try:
        backend()
    except DetectorMissing:
        lacking = "a landmarks file with every required point" if landmarks else "a landmarks file"
        raise MienError(f"no face landmark detector here (install mediapipe==0.10.21 or set "
                        f"MIEN_LANDMARK_PYTHON): name {lacking} (mien/landmarks@1) to rig this mesh") from None
    detected = _detect(mesh, landmarks)
    return {**detected, **given}, units, parts, ("detected" + (f", {len(given)} from {Path(landmarks).name}"
                                                               if landmarks else ""))


def _detect(mesh: Path, landmarks: str | os.PathLike[str] | None) -> dict[str, object]:
    """Detected feature points, through ``mien rig --save-landmarks`` in a child process: the detector
    renders through EGL, which must not become current on the window's thread (see app.window_gl)."""
    import subprocess
    import sys
    import tempfile

    from facecore import meshio

    with tempfile.TemporaryDirectory(prefix="mien-rig-") as tmp:
        saved = Path(tmp) / "points.landmarks.yaml"
        cmd = [sys.executable, "-m", "app", "rig", str(mesh), "-o", str(Path(tmp) / "face.yaml"),
               "--save-landmarks", str(saved)] + (["--landmarks", str(landmarks)] if landmarks else [])
        try:
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise MienError(f"{mesh}: feature point detection did not run ({e}); name a landmarks file") from None
        if not saved.exists():
            lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
            why = lines[-1].removeprefix("mien: ") if lines else f"exit code {run.returncode}"
            raise MienError(f"detection failed: {why}; name a landmarks file")
        points, _units, _parts = meshio.read_landmarks(saved)
    return dict(points)


def rig_face(st: StudioState, points: dict[str, object]) -> Face:
    """Rig the open mesh (``st.rig``) on ``points`` (FDP -> vertex index, or a raw point as the landmarks
    file gave it) with the template: the refit after every point move. Times it into ``st.rig.refit_ms``.
    A 7.1 given as an interior point (the head pivot) is kept as given while it is not moved."""
    import copy

    from facecore import meshio

    rig = st.rig
    assert rig.positions is not None and rig.triangles is not None, "no mesh open in rig mode"
    pts = dict(points)
    raw71 = rig.raw_points.get("7.1")
    if raw71 is not None and not isinstance(raw71, (int, np.integer)) and rig.face is not None \
            and pts.get("7.1") == rig.face.landmarks.get("7.1"):
        pts["7.1"] = raw71
    t0 = time.perf_counter()
    # Each face keeps its own surface: the fit writes the way back to the file's axes into it.
    face = meshio.rig_arrays(rig.positions, rig.triangles, pts, units=rig.units, parts=rig.parts,
                             where=rig.source or "rig mode", name=Path(rig.mesh_path or "face").stem,
                             mesh=rig.mesh_path or "<mesh>", surface=copy.copy(rig.surface))
    rig.refit_ms = (time.perf_counter() - t0) * 1000.0
    rig.face = face
    return face


def move_rig_point(st: StudioState, fdp: str, vertex: int) -> bool:
    """One undoable ``rig.point``: ``fdp`` to mesh vertex ``vertex``, the rig refitted."""
    if st.rig.positions is None:
        st.error("rig mode: open a mesh first (File > Open mesh...)")
        return False
    cmd = st.run("rig.point", fdp=fdp, vertex=vertex, refit=lambda pts: rig_face(st, pts))
    if cmd is None:
        return False
    st.say(f"moved {fdp} to vertex {vertex}; refit {st.rig.refit_ms:.0f} ms")
    return True


def save_face_files(st: StudioState, path: str | os.PathLike[str]) -> bool:
    """Write the document's face (``mien/face@1``/``@2``, atomic) and beside it the feature points it was
    rigged from (``<name>.landmarks.yaml``, mien/landmarks@1, vertex indices of the mesh file), so
    ``mien rig MESH --landmarks`` rigs it again. The document then names the saved face."""
    from facecore.face import save_face

    target = Path(path).expanduser()
    if target.suffix not in (".yaml", ".yml"):
        target = target.with_name(target.name + ".face.yaml")
    stem = target.name.removesuffix(".yaml").removesuffix(".yml").removesuffix(".face")
    lm_path = target.with_name(stem + ".landmarks.yaml")
    face = st.face
    points: dict[str, object] = {k: int(v) for k, v in face.landmarks.items()}
    raw71 = st.rig.raw_points.get("7.1")
    if raw71 is not None and not isinstance(raw71, (int, np.integer)) and st.rig.face is not None:
        points["7.1"] = [float(x) for x in np.asarray(raw71, dtype=np.float64)]
    doc: dict[str, object] = {"schema": "mien/landmarks@1"}
    if st.rig.units:
        doc["units"] = st.rig.units
    doc["points"] = points
    if st.rig.parts:
        doc["parts"] = dict(st.rig.parts)
    try:
        atomic_write_text(lm_path, dump_yaml(doc))
        save_face(face, target)
    except (OSError, MienError) as e:
        st.error(f"{target}: cannot save the face ({getattr(e, 'strerror', None) or e})")
        return False
    st.doc.attach_face(face, str(target))
    st.say(f"saved {target} and {lm_path.name}")
    return True


def sync_face(st: StudioState) -> None:
    """Rebuild the GL side when the document's face changed under it (a rig point moved, or undone),
    keeping the camera: the same mesh, refitted, is where the animator was looking."""
    if st.renderer is None or st.renderer.face is st.face:
        return
    camera = st.camera
    scene.rebuild_renderer(st)
    if camera is not None and st.rig.positions is not None and st.face.n_vertices == len(st.rig.positions):
        st.camera = camera
    st.rig.marker_cache = None
    if st.library is not None:
        st.library.invalidate()


# --------------------------------------------------------------------------------------------- autosave


def autosave(st: StudioState, now: float | None = None, force: bool = False) -> bool:
    """Write the document to the autosave file if it changed since the last autosave (every
    ``AUTOSAVE_SECONDS`` at most). Returns whether it wrote."""
    now = time.perf_counter() if now is None else now
    if st.screenshot_mode or not st.doc.dirty or st.doc.revision == st.autosave_revision:
        return False
    if not force and now - st.autosave_time < AUTOSAVE_SECONDS:
        return False
    doc = document_to_doc(st.doc)
    doc["autosave_of"] = str(st.doc.path) if st.doc.path else None
    try:
        atomic_write_text(paths.autosave_path(), dump_yaml(doc))
    except OSError as e:
        st.say(f"autosave failed: {e.strerror}")
        return False
    st.autosave_revision = st.doc.revision
    st.autosave_time = now
    return True


def remove_autosave() -> None:
    try:
        paths.autosave_path().unlink()
    except FileNotFoundError:
        pass
    except OSError:
        pass


def recover(st: StudioState) -> bool:
    """Load the autosave into a new document (dirty, so the animator saves it somewhere)."""
    p = paths.autosave_path()
    try:
        raw, _ = load_document(p, "studio")
        origin = raw.pop("autosave_of", None)
        doc = document_from_doc(raw, p)
    except MienError as e:
        st.error(f"cannot recover: {e}")
        return False
    doc.attach_face(load_face(doc.face_path) if doc.face_path else st.face, doc.face_path)
    doc.path = Path(origin) if isinstance(origin, str) else None
    replace_document(st, doc)
    # Recovered work is unsaved work, though nothing in it changed since it was read.
    doc.history.mark_dirty()
    st.say("recovered the autosaved document")
    return True


__all__ = ["AUTOSAVE_SECONDS", "autosave", "do_then", "export", "guard_unsaved", "move_rig_point", "new_document",
           "open_mesh", "open_path", "read_any", "recover", "remove_autosave", "replace_document", "rig_face", "save",
           "save_face_files", "sync_face"]
