"""Rig: bring your own head mesh in, correct its feature points by dragging them, try the fresh rig.

*File > Open mesh...* loads a mesh (OBJ, PLY, GLB, ...) and rigs it (:func:`app.studio.actions.open_mesh`):
the feature points come from the detector when there is one, else from a landmarks file named here; what
is missing is one line in this panel. The points are drawn over the viewport as labelled markers
(``##rig_8.3``); hover one for where it belongs (:data:`FDP_GUIDE`), drag it along the surface and it
snaps to the vertex under the mouse (the renderer's pick buffer). Letting go is one undoable ``rig.point``
command that refits the whole rig on the moved point: a refit takes about a second on a 30k-vertex head,
so the rig refits on release, not on every frame of the drag. The document's face is the fresh face, so
the Controls sliders try it out at once, and the Muscles overlay shows the new muscles and zones.
*Save face...* writes the face file and the points beside it, for ``mien rig MESH --landmarks``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from imgui_bundle import imgui

from facecore.face import fdp_sort_key

from .. import actions
from ..state import Popup, StudioState

MARKER_BUTTON = 12.0  # px: the grab area of a marker
#: Where each MPEG-4 feature point belongs (ISO/IEC 14496-2 Annex C names, as Mien reads them:
#: docs/head.md "Feature points"). Odd numbers are the subject's left (+x), even the right.
FDP_GUIDE: dict[str, str] = {
    "2.1": "bottom of the chin (gnathion), on the midline",
    "2.2": "inner upper lip, middle: where the lips meet, on the midline",
    "2.3": "inner lower lip, middle: where the lips meet, on the midline",
    "2.4": "inner lip corner, left", "2.5": "inner lip corner, right",
    "2.6": "inner upper lip, halfway to the left corner", "2.7": "inner upper lip, halfway to the right corner",
    "2.8": "inner lower lip, halfway to the left corner", "2.9": "inner lower lip, halfway to the right corner",
    "2.10": "chin boss: the front-most point of the chin",
    "2.11": "chin, left corner", "2.12": "chin, right corner",
    "2.13": "jaw angle, left", "2.14": "jaw angle, right",
    "3.1": "upper lid margin above the left pupil", "3.2": "upper lid margin above the right pupil",
    "3.3": "lower lid margin below the left pupil", "3.4": "lower lid margin below the right pupil",
    "3.5": "left pupil: the front pole of the eyeball", "3.6": "right pupil: the front pole of the eyeball",
    "3.7": "outer corner of the left eye", "3.8": "outer corner of the right eye",
    "3.9": "lower edge of the left lower lid", "3.10": "lower edge of the right lower lid",
    "3.11": "inner corner of the left eye", "3.12": "inner corner of the right eye",
    "3.13": "left upper lid crease", "3.14": "right upper lid crease",
    "4.1": "inner end of the left eyebrow", "4.2": "inner end of the right eyebrow",
    "4.3": "middle (highest point) of the left eyebrow", "4.4": "middle (highest point) of the right eyebrow",
    "4.5": "outer end of the left eyebrow", "4.6": "outer end of the right eyebrow",
    "5.1": "left cheek, below the eye", "5.2": "right cheek, below the eye",
    "5.3": "left cheekbone", "5.4": "right cheekbone",
    "7.1": "top of the spine: the nape on the midline at its height (the head pivot)",
    "8.1": "outer upper lip, middle: top of the upper lip's red, on the midline",
    "8.2": "outer lower lip, middle: bottom of the lower lip's red, on the midline",
    "8.3": "left mouth corner (outer lip contour)", "8.4": "right mouth corner (outer lip contour)",
    "8.5": "outer upper lip contour, halfway to the left corner",
    "8.6": "outer upper lip contour, halfway to the right corner",
    "8.7": "outer lower lip contour, halfway to the left corner",
    "8.8": "outer lower lip contour, halfway to the right corner",
    "8.9": "peak of the upper lip (Cupid's bow), left", "8.10": "peak of the upper lip (Cupid's bow), right",
    "9.1": "left nostril border (the ala)", "9.2": "right nostril border (the ala)",
    "9.3": "nose tip", "9.15": "nose base (subnasale), where the nose meets the upper lip",
    "10.1": "top of the left ear", "10.2": "top of the right ear",
    "10.3": "back of the left ear", "10.4": "back of the right ear",
    "10.5": "bottom of the left ear lobe", "10.6": "bottom of the right ear lobe",
    "10.7": "upper attachment of the left ear", "10.8": "upper attachment of the right ear",
    "10.9": "lower attachment of the left ear", "10.10": "lower attachment of the right ear",
    "11.1": "hairline, middle", "11.2": "hairline, right border", "11.3": "hairline, left border",
    "11.4": "top of the skull", "11.5": "top of the hair (no hair: the top of the skull)",
    "11.6": "back of the skull",
}


def guide(fdp: str) -> str:
    """One line: where feature point ``fdp`` belongs."""
    return FDP_GUIDE.get(fdp, "MPEG-4 feature point (ISO/IEC 14496-2 Annex C)")


def live(st: StudioState) -> bool:
    """Whether the document's face is the mesh being rigged: the session's last face, or one of the same
    mesh that an undo brought back (a ``rig.point`` swaps faces of one mesh; File > Open ends the session)."""
    rig = st.rig.face
    face = st.face
    return rig is not None and st.rig.positions is not None and (
        face is rig or face.faces is rig.faces
        or (face.faces.shape == rig.faces.shape and bool(np.array_equal(face.faces, rig.faces))))


def ask_save_face(st: StudioState) -> None:
    """The Save face popup, at the saved face's path, else beside the mesh (``head.obj`` -> ``head.face.yaml``)."""
    mesh = Path(st.rig.mesh_path or "face")
    st.popups.append(Popup("save_face", path_input=st.doc.face_path or str(mesh.with_suffix("")) + ".face.yaml"))


def rig_panel(st: StudioState) -> None:
    rig = st.rig
    if imgui.button("Open mesh...##rig_open"):
        actions.guard_unsaved(st, "open_mesh_dialog")
    imgui.same_line()
    imgui.text(rig.mesh_path or "no mesh open (OBJ, PLY, GLB)")
    imgui.set_next_item_width(-110)
    _, rig.landmarks_input = imgui.input_text("##rig_landmarks", rig.landmarks_input)
    imgui.same_line()
    if imgui.button("Use landmarks##rig_use") and rig.mesh_path:
        actions.open_mesh(st, rig.mesh_path, rig.landmarks_input or None)
    if imgui.is_item_hovered():
        imgui.set_tooltip("a mien/landmarks@1 file: FDP id -> vertex index or [x, y, z]; its points override "
                          "the detected ones")
    if rig.message:
        imgui.text_colored(imgui.ImVec4(1.0, 0.6, 0.2, 1.0), rig.message)
    if not live(st):
        imgui.text_disabled("Open a mesh to rig it; its feature points appear in the viewport.")
        return
    face = st.face
    r = face.rig
    imgui.text(f"{face.n_vertices} vertices, {len(face.landmarks)} feature points ({rig.source}); "
               f"{len(r.muscles)} muscles, {len(r.sphincters)} sphincters")
    imgui.text(f"last refit {rig.refit_ms:.0f} ms (the rig refits when a marker is let go)")
    changed, rig.active = imgui.checkbox("Show markers##rig_markers", rig.active)
    imgui.same_line()
    c2, st.view.show_muscles = imgui.checkbox("Muscles##rig_muscles", st.view.show_muscles)
    if changed or c2:
        st.needs_redraw = True
    imgui.same_line()
    if imgui.button("Save face...##rig_save"):
        ask_save_face(st)
    imgui.separator()
    imgui.begin_child("##rig_points")
    for fdp in sorted(face.landmarks, key=fdp_sort_key):
        if imgui.selectable(f"{fdp:>5}  vertex {face.landmarks[fdp]}##rig_pt_{fdp}", rig.point == fdp)[0]:
            rig.point = fdp
        if imgui.is_item_hovered():
            imgui.set_tooltip(f"FDP {fdp}: {guide(fdp)}")
        imgui.same_line(190)
        imgui.text_disabled(guide(fdp))
    imgui.end_child()


# ------------------------------------------------------------------------------------ viewport markers


def marker_positions(st: StudioState, ids: list[str]) -> np.ndarray:
    """(k, 3) where the feature points ``ids`` are on the face as shown (cached per face and state)."""
    face = st.face
    key = (id(face), st.current_state().tobytes(), tuple(ids))
    cache = st.rig.marker_cache
    if cache is None or cache[0] != key:
        pos = st.positions()[[face.landmarks[i] for i in ids]]
        st.rig.marker_cache = (key, np.asarray(pos, dtype=np.float64))
    assert st.rig.marker_cache is not None
    return st.rig.marker_cache[1]


def facing_camera(st: StudioState, vertices: list[int], positions: np.ndarray) -> np.ndarray:
    """(k,) bool: whether each vertex's surface (its rest normal) faces the camera, so its marker is on the
    visible side of the head (the ear and skull points behind it are not drawn as grabbable)."""
    face = st.face
    idx = np.asarray(vertices, dtype=np.int64)
    tri = face.faces[np.isin(face.faces, idx).any(axis=1)]
    p = face.rest
    n_tri = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    normals = np.zeros((face.n_vertices, 3))
    for c in range(3):
        np.add.at(normals, tri[:, c], n_tri)
    assert st.camera is not None
    _right, _up, back = st.camera.basis()
    eye = st.camera.target + np.asarray(back) * st.camera.distance
    n = normals[idx] / np.maximum(np.linalg.norm(normals[idx], axis=1, keepdims=True), 1e-30)
    to_eye = (eye - positions) / np.maximum(np.linalg.norm(eye - positions, axis=1, keepdims=True), 1e-30)
    # A little past edge-on still counts: the chin's underside (2.1) stays grabbable from the front.
    out: np.ndarray = np.einsum("ij,ij->i", n, to_eye) > -0.3
    return out


def draw_markers(st: StudioState, size: tuple[int, int], origin: Any) -> None:
    """Every feature point as a labelled marker (``##rig_8.3``) over the image; drag one along the surface
    (it snaps to the vertex under the mouse), let go to move the point and refit the rig."""
    from . import viewport

    rig = st.rig
    face = st.face
    ids = sorted(face.landmarks, key=fdp_sort_key)
    if rig.point in ids:  # the chosen point last: where markers overlap it is the one grabbed
        ids = [i for i in ids if i != rig.point] + [rig.point]
    world = marker_positions(st, ids)
    screen = viewport.project(st, world, size)
    front = facing_camera(st, [face.landmarks[i] for i in ids], world)
    dl = imgui.get_window_draw_list()
    half = MARKER_BUTTON / 2.0
    for fdp, (x, y, _depth), seen in zip(ids, screen, front, strict=True):
        if rig.dragging == fdp and rig.drag_vertex is not None:
            (x, y, _), = viewport.project(st, _vertex_shown(st, rig.drag_vertex)[None, :], size)
            seen = True
        if not (0 <= x < size[0] and 0 <= y < size[1]):
            continue
        cx, cy = origin.x + x, origin.y + y
        if not seen:  # behind the head: a faint dot, turn the view to grab it
            dl.add_circle_filled(imgui.ImVec2(cx, cy), 2.0, imgui.IM_COL32(120, 255, 140, 70))
            continue
        imgui.set_cursor_screen_pos(imgui.ImVec2(cx - half, cy - half))
        imgui.set_next_item_allow_overlap()
        imgui.invisible_button(f"##rig_{fdp}", imgui.ImVec2(MARKER_BUTTON, MARKER_BUTTON))
        hovered = imgui.is_item_hovered()
        if imgui.is_item_activated():
            rig.point = rig.dragging = fdp
            rig.drag_vertex = int(face.landmarks[fdp])
        if imgui.is_item_active() and rig.dragging == fdp:
            m = imgui.get_io().mouse_pos
            v = _vertex_under(st, m.x - origin.x, m.y - origin.y)
            if v is not None:
                rig.drag_vertex = v
        if imgui.is_item_deactivated() and rig.dragging == fdp:
            target, rig.dragging, rig.drag_vertex = rig.drag_vertex, None, None
            if target is not None and target != face.landmarks[fdp]:
                actions.move_rig_point(st, fdp, target)
        if hovered and rig.dragging is None:
            imgui.set_tooltip(f"FDP {fdp}: {guide(fdp)}\nvertex {face.landmarks[fdp]}; drag along the surface to "
                              "move it (the rig refits when you let go)")
        selected = fdp == rig.point
        col = imgui.IM_COL32(255, 200, 40, 255) if selected else imgui.IM_COL32(120, 255, 140, 230)
        if rig.dragging == fdp:
            col = imgui.IM_COL32(255, 90, 60, 255)
        rad = 5.0 if selected or hovered else 3.5
        dl.add_circle_filled(imgui.ImVec2(cx, cy), rad, col)
        dl.add_circle(imgui.ImVec2(cx, cy), rad + 1.0, imgui.IM_COL32(0, 0, 0, 160))
        dl.add_text(imgui.ImVec2(cx + 6, cy - 7), imgui.IM_COL32(0, 0, 0, 200), fdp)
        dl.add_text(imgui.ImVec2(cx + 5, cy - 8), col, fdp)


def _vertex_shown(st: StudioState, v: int) -> np.ndarray:
    if st.renderer is not None:
        return np.asarray(st.renderer.vertex_position(int(v)), dtype=np.float64)
    return np.asarray(st.face.rest[int(v)], dtype=np.float64)


def _vertex_under(st: StudioState, x: float, y: float) -> int | None:
    """The mesh vertex under viewport pixel (x, y) (the last full draw's pick buffer), or None off the
    mesh. Only the full mesh is drawn in rig mode, so the vertex is the face's own."""
    if st.renderer is None:
        return None
    try:
        hit = st.renderer.pick(x * st.render_scale, y * st.render_scale)
    except RuntimeError:
        return None
    return None if hit is None else int(hit.vertex)
