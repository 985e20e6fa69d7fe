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
    """Export the motion by the file's suffix: ``.glb`` / ``.gltf`` (morph targets and animation),
    ``.csv`` (times and the 39 controls), ``.png`` (the viewport as shown). Errors are messages."""
    target = Path(path).expanduser()
    suffix = target.suffix.lower()
    try:
        if suffix in (".glb", ".gltf"):
            from app.export.gltf import write_gltf

            times, values = document_motion(st.doc)
            baked = write_gltf(target, st.face, times, values, name=st.doc.name)
            err = getattr(baked, "max_error", None)
            extra = f" (baking error {err * 1000:.3f} mm)" if isinstance(err, float) else ""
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
    """Run ``then`` ("new", "open:<path>", "open_dialog", "quit") now, or after asking about unsaved work."""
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
    elif then == "quit":
        st.exit_confirmed = True
        remove_autosave()
        hello_imgui.get_runner_params().app_shall_exit = True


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


__all__ = ["AUTOSAVE_SECONDS", "autosave", "do_then", "export", "guard_unsaved", "new_document", "open_path",
           "read_any", "recover", "remove_autosave", "replace_document", "save"]
