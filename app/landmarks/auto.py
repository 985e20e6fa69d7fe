"""Automatic feature points: render the mesh, detect a face, lift the landmarks to the surface, map them to
MPEG-4 FDPs, combine the views and check the result.

1. Orientations: the mesh as stored (+y up, facing +z, glTF's and most tools' convention), then turned to
   face -z, then +z up (facing -y, then +y); the first in which Face Mesh finds a face is kept.
2. A front view framing the whole mesh finds the face; the face's own box then frames the views the points
   are read from: the front and ``yaws`` (a camera turned toward the subject's left and right).
3. Each landmark is lifted through the ID buffer (:mod:`app.landmarks.views`): the surface point nearest
   the camera within a couple of ID pixels, so a point on the lip parting line lands on a lip, not in the
   0.3 mm gap between them.
4. Each FDP (:mod:`app.landmarks.mapping`) is read from the front view or from the front and its own
   side's yaw view (weighted by how squarely each sees the surface): a blend of landmarks, or a place on a
   Face Mesh contour its definition names (halfway along the lip between the midline and the corner, the
   top of the brow's upper contour, the lid margin where it crosses the vertical through the pupil).
5. Then finished on the mesh, in the face frame, where the definition is geometric: the pupils 3.5 / 3.6
   are the eyeball's front pole where the iris centre landed on an eyeball (else, with no eyeball, they
   are estimated on the iris centre's ray at the depth of the lid margins); the points defined by the
   pupil's vertical are read again through it; the eye corners are the skin of the lid opening's wall
   nearest the eyeball on the corner's line of sight; the nostril borders the foot of the nose wing;
   where the skin is mirror-symmetric, the midline points are moved onto the symmetry plane, the nose
   base 9.15 is the bottom of the profile's hollow between the nose tip and the upper lip, and each
   left/right pair becomes one point and its mirror image; the chin 2.1 is the bottom of the chin's curve
   on the midline profile (its lowest point, or where it turns from facing forward to facing down); the
   nose tip 9.3 and the chin boss 2.10 the front-most skin there. Each point ends on a vertex.
6. Checks (:func:`check_points`): sides, vertical order, proportions.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError

from .mapping import Rule, all_rules

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Image size the detector sees (px, square) and how much finer the ID buffer is.
SIZE = 448
SUPERSAMPLE = 2
#: Yaw angles (degrees) of the side views; 0 is the front.
YAWS = (30.0, -30.0)
#: Lifting window: ID-buffer pixels either side of a landmark's pixel.
WINDOW = 2
#: The face's box is enlarged by this for the views the points are read from (Face Mesh's face detector
#: wants some head around the face).
FACE_MARGIN = 1.3


def _rot_x(deg: float) -> F64:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


#: (what it is called in a message, rotation taking the mesh into +y up / facing +z).
ORIENTATIONS: tuple[tuple[str, F64], ...] = (
    ("+y up facing +z", np.eye(3)),
    ("+y up facing -z", np.diag([-1.0, 1.0, -1.0])),
    ("+z up facing -y", _rot_x(-90.0)),
    ("+z up facing +y", np.diag([-1.0, 1.0, -1.0]) @ _rot_x(-90.0)),
)


class NoFaceFound(MienError):
    """The detector found no face in any orientation tried."""


@dataclass
class Detection:
    """What :func:`find_landmarks` found.

    Attributes
    ----------
    points : FDP id -> vertex index, or a (3,) point in mesh units (a pupil estimated without an eyeball)
    positions : FDP id -> (3,) the point in mesh units (the vertex's position, or the estimate)
    source : FDP id -> how it was placed ("front", "front+yaw30", "estimated", ...)
    orientation : the orientation the face was found in
    views : the rendered views (for debugging pictures), with their landmarks (478, 3) or None
    """

    points: dict[str, int | F64]
    positions: dict[str, F64]
    source: dict[str, str]
    orientation: str
    views: list[tuple[object, F64 | None]] = field(default_factory=list)


def _blend_xy(lm: F64, blend: tuple[tuple[int, float], ...]) -> F64:
    w = np.array([w for _, w in blend])
    out: F64 = w @ lm[[i for i, _ in blend], :2] / w.sum()
    return out


def _on_contour(c: F64, x: float) -> F64 | None:
    """The point of the polyline ``c`` (n, 2) where it crosses the vertical at ``x`` (the first crossing
    from its start), or None where it does not reach there."""
    for a, b in zip(c[:-1], c[1:], strict=True):
        if min(a[0], b[0]) <= x <= max(a[0], b[0]) and a[0] != b[0]:
            t = (x - a[0]) / (b[0] - a[0])
            out: F64 = a + t * (b - a)
            return out
    return None


def _hair_end(image: NDArray[np.uint8], lm: F64, upper: tuple[int, ...], lower: tuple[int, ...], last: bool
              ) -> F64 | None:
    """Where a dark band between two contours (a brow between its upper and lower contour, (n,) Face Mesh
    indices from the inner end) ends, walking its centre line from the middle toward the ``last`` (else the
    first) end: normalised (2,), or None where the band is not darker than the skin above it or runs to
    the contours' end."""
    h, w = image.shape[:2]
    lum = image.astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    scale = np.array([w, h], dtype=np.float64)
    up, lo = lm[list(upper), :2] * scale, lm[list(lower), :2] * scale
    mid = 0.5 * (up + lo)

    def at(p: F64) -> float:
        x, y = int(np.clip(p[0], 1, w - 2)), int(np.clip(p[1], 1, h - 2))
        return float(lum[y - 1:y + 2, x - 1:x + 2].mean())

    inner = range(1, len(mid) - 1)
    band = float(np.median([at(mid[i]) for i in inner]))
    skin = float(np.median([at(up[i] + (up[i] - lo[i])) for i in inner]))
    if not band < 0.6 * skin:  # no brow to be seen: the detector's end stays
        return None
    thr = 0.5 * (band + skin)
    c = len(mid) // 2
    path = mid[c:] if last else mid[c::-1]
    pts = np.concatenate([np.linspace(a, b, max(2, int(np.linalg.norm(b - a) * 2)), endpoint=False)
                          for a, b in zip(path[:-1], path[1:], strict=True)] + [path[-1:]])
    dark = np.array([at(p) < thr for p in pts])
    if dark.all():
        return None
    end = int(np.argmin(dark)) - 1  # the last dark sample before the first bright one
    if end < 0:
        return None
    out: F64 = pts[end] / scale
    return out


def rule_xy(rule: Rule, lm: F64, at_x: dict[int, float] | None = None,
            image: NDArray[np.uint8] | None = None) -> F64:
    """Where ``rule`` reads its point in an image whose landmarks are ``lm`` (478, 3): (2,) normalised.

    A contour rule (:class:`app.landmarks.mapping.Rule`'s ``along`` / ``at``) reads the contour there:
    halfway across between its ends, at its top, or where it crosses the vertical through a landmark; the
    fixed ``blend`` where the contour does not reach. ``at_x`` (landmark -> image x) stands in for the named
    landmark's x (the pupil's pixel, where the mesh has eyeballs)."""
    if rule.along:
        c = lm[list(rule.along), :2]
        x: float | None = None
        if rule.at in ("first", "last"):
            if rule.hair and image is not None:
                end = _hair_end(image, lm, rule.along, rule.hair, rule.at == "last")
                if end is not None:
                    return end
            out: F64 = c[0] if rule.at == "first" else c[-1]
            return out
        if rule.at == "mid":
            x = 0.5 * float(c[0, 0] + c[-1, 0])
        elif rule.at.startswith("x:"):
            i = int(rule.at[2:])
            x = (at_x or {}).get(i, float(lm[i, 0]))
        elif rule.at == "top":
            # the contour's top between landmarks: the vertex of the parabola through its highest landmark
            # and the two beside it (image y grows downward), kept between those two
            j = int(np.clip(np.argmin(c[:, 1]), 1, len(c) - 2))
            a, b, _ = np.polyfit(c[j - 1:j + 2, 0], c[j - 1:j + 2, 1], 2)
            if a > 0:
                x = float(np.clip(-b / (2 * a), c[j - 1:j + 2, 0].min(), c[j - 1:j + 2, 0].max()))
        if x is not None:
            p = _on_contour(c, x)
            if p is not None:
                return p
    return _blend_xy(lm, rule.blend)


def _lift(view, lm: F64, blend: tuple[tuple[int, float], ...] | F64, eye: F64,  # type: ignore[no-untyped-def]
          allowed: NDArray[np.bool_] | None = None) -> tuple[int, F64] | None:
    """A blend of landmarks ``lm`` (478, 3), or a normalised image point (2,), lifted through ``view``'s ID
    buffer: (triangle, point) of the hit nearest the camera within :data:`WINDOW` ID pixels (on an
    ``allowed`` triangle), or None."""
    xy = blend if isinstance(blend, np.ndarray) else _blend_xy(lm, blend)
    h, w = view.triangle.shape
    cx, cy = int(xy[0] * w), int(xy[1] * h)
    for grow in (1, 3, 6):  # nothing allowed nearby (a lid margin over the eyeball): look a little wider
        r = WINDOW * grow
        y0, y1 = max(cy - r, 0), min(cy + r + 1, h)
        x0, x1 = max(cx - r, 0), min(cx + r + 1, w)
        tri = view.triangle[y0:y1, x0:x1].ravel()
        pts = view.world[y0:y1, x0:x1].reshape(-1, 3).astype(np.float64)
        ok = tri >= 0
        if allowed is not None:
            ok[ok] = allowed[tri[ok]]
        if not ok.any():
            continue
        if grow == 1:
            j = int(np.argmin(np.linalg.norm(pts[ok] - eye, axis=1)))
        else:
            yy, xx = np.mgrid[y0:y1, x0:x1]
            j = int(np.argmin(((yy.ravel() - cy) ** 2 + (xx.ravel() - cx) ** 2)[ok]))
        return int(tri[ok][j]), pts[ok][j]
    return None


def _facing(normals: F64, tri: int, direction: F64) -> float:
    return float(abs(normals[tri] @ direction))


def find_landmarks(verts: F64, faces: I64, *, mesh: str = "<mesh>", labels: NDArray[np.int16] | None = None,
                   size: int = SIZE, yaws: tuple[float, ...] = YAWS, keep_views: bool = False) -> Detection:
    """Feature points of a head mesh (V, 3) / (F, 3), found by rendering it and running Face Mesh.

    Raises :class:`app.landmarks.detect.DetectorMissing` without a detector, :class:`NoFaceFound` (one
    line naming ``mesh`` and what was tried) when no view shows a face, :class:`MienError` when the points
    found fail :func:`check_points`.
    """
    from .detect import backend, detect
    from .views import ViewRenderer, camera_for

    backend()  # fail early, before rendering, when there is no detector
    verts = np.asarray(verts, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    tried = []
    for name, rot in ORIENTATIONS:
        v = verts @ rot.T
        vr = ViewRenderer(v, faces, labels)
        try:
            first = vr.render(camera_for(v, 0.0), size, SUPERSAMPLE)
            (lm0,) = detect([first.image])
            tried.append(name)
            if lm0 is None:
                continue
            # 2. the face's box from the first view's landmarks, then the views the points are read from
            hits = [_lift(first, lm0, ((i, 1.0),), first.eye) for i in range(468)]
            box = np.array([p for t, p in (h for h in hits if h is not None)])
            if len(box) < 100:
                continue
            views = [vr.render(camera_for(box, yaw, margin=FACE_MARGIN), size, SUPERSAMPLE)
                     for yaw in (0.0, *yaws)]
            found = detect([x.image for x in views])
            if found[0] is None:
                continue
            det = _points(v, faces, views, found, mesh, labels)
        finally:
            vr.release()
        # back into the mesh's own axes
        det.positions = {k: p @ rot for k, p in det.positions.items()}
        det.points = {k: (p if isinstance(p, int) else np.asarray(p) @ rot) for k, p in det.points.items()}
        det.orientation = name
        if keep_views:
            det.views = list(zip(views, found, strict=True))
        check_points(det.positions, mesh)
        return det
    raise NoFaceFound(f"{mesh}: no face found: rendered it front-on ({', '.join(tried)}) and ran MediaPipe Face "
                      f"Mesh on each view; give the feature points with --landmarks FILE")


def _skin_triangles(v: F64, faces: I64, labels: NDArray[np.int16] | None, front, lm: F64 | None,  # type: ignore[no-untyped-def]
                    comp: I64) -> NDArray[np.bool_]:
    """Triangles a skin feature point may land on: the connected piece under the nose tip, less any part
    labelled eye, eyelash, tooth or mouth (a lid margin must not land on the eyeball behind it)."""
    from facecore.face import PARTS

    ok = np.ones(len(faces), dtype=bool)
    if lm is not None:
        hit = _lift(front, lm, ((4, 1.0),), front.eye)
        if hit is not None:
            ok = comp[faces[:, 0]] == comp[faces[hit[0], 0]]
    if labels is not None:
        not_skin = [PARTS.index(p) for p in ("eye_l", "eye_r", "sclera", "iris", "pupil", "cornea", "eyelashes",
                                             "upper_teeth", "lower_teeth", "gums", "tongue", "shell")
                    if p in PARTS]
        ok &= ~np.isin(labels[faces], not_skin).all(axis=1)
    return ok


def _pixel_of(view, p: F64) -> F64 | None:  # type: ignore[no-untyped-def]
    """Normalised image coordinates (2,) of the ID-buffer pixel whose surface point is nearest ``p``, or
    None where that pixel is farther from it than 1 % of the camera distance (hidden from this view)."""
    h, w = view.triangle.shape
    ok = view.triangle.ravel() >= 0
    d = np.linalg.norm(view.world.reshape(-1, 3)[ok] - p.astype(np.float32), axis=1)
    j = int(np.argmin(d))
    if d[j] > 0.01 * float(np.linalg.norm(view.eye - p)):
        return None
    y, x = divmod(int(np.flatnonzero(ok)[j]), w)
    return np.array([(x + 0.5) / w, (y + 0.5) / h])


def _points(v: F64, faces: I64, views: list, found: list[F64 | None], mesh: str,  # type: ignore[type-arg]
            labels: NDArray[np.int16] | None = None) -> Detection:
    from facecore.head.meshing import components
    from facecore.template import face_frame

    tri_n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    tri_n /= np.maximum(np.linalg.norm(tri_n, axis=1, keepdims=True), 1e-30)
    rules = all_rules()
    comp = components(len(v), faces)
    skin = _skin_triangles(v, faces, labels, views[0], found[0], comp)

    def place(k: str, at_x: dict[int, list[float | None]] | None = None) -> tuple[int, F64, str] | None:
        got = _combine(k, rules[k], views, found, tri_n, None if k in ("3.5", "3.6") else skin, at_x)
        if got is None:  # nothing of the skin near it (an eye that is not told apart): take what is there
            got = _combine(k, rules[k], views, found, tri_n, None, at_x)
        return got

    # 4. every FDP from its rule
    raw: dict[str, tuple[int, F64, str]] = {}
    for k in rules:
        got = place(k)
        if got is not None:
            raw[k] = got
    missing = [k for k in ("3.5", "3.6", "2.1") if k not in raw]
    if missing:
        raise NoFaceFound(f"{mesh}: a face was found but {', '.join(missing)} did not land on the mesh; "
                          f"give the feature points with --landmarks FILE")
    fr = face_frame({k: p for k, (_, p, _) in raw.items()})
    local = (v - fr.origin) @ fr.rot.T
    # 5a. the pupils: where the iris centre landed on an eyeball (a piece of the mesh apart from the skin),
    # its front pole, the eyeball's most forward point along the face's forward axis (the detector's iris
    # centre is a guess where the eyes are not drawn with an iris)
    skin_comp = set(comp[faces[skin, 0]].tolist()) if skin.any() else set()
    for pupil in ("3.5", "3.6"):
        tri, p, src = raw[pupil]
        c = comp[faces[tri, 0]]
        if c in skin_comp:
            continue
        q = (p - fr.origin) @ fr.rot.T
        ball = np.flatnonzero((comp == c) & (np.linalg.norm(local - q, axis=1) < 0.25 * fr.es))
        if ball.size:
            j = int(ball[np.argmax(local[ball, 2])])
            raw[pupil] = (-1 - j, v[j], src + "+pole")
    # 5a'. the eye corners, where the lids meet the eyeball: a corner's pixel sees the wall of the lid
    # opening at a grazing angle, and the surface it lifts to can lie anywhere down that wall (on the
    # built-in head, in front of the cornea); along the corner's line of sight, the wall's skin nearest
    # the eyeball
    skin_verts = np.zeros(len(v), dtype=bool)
    skin_verts[faces[skin].ravel()] = True
    for pupil, corners in (("3.5", ("3.7", "3.11")), ("3.6", ("3.8", "3.12"))):
        if raw[pupil][0] >= 0 or not raw[pupil][2].endswith("+pole"):
            continue
        ball = v[comp == comp[-1 - raw[pupil][0]]]
        for k in corners:
            if k in raw:
                wall = _wall_nearest(v, skin_verts, raw[k][1], views[0].eye, ball, fr.es)
                if wall is not None:
                    raw[k] = (-1 - wall, v[wall], raw[k][2] + "+eyeball")
    fr = face_frame({k: p for k, (_, p, _) in raw.items()})  # again, with the pupils found
    local = (v - fr.origin) @ fr.rot.T
    # 5b. the points defined by the vertical through the pupil, read again there
    at_x: dict[int, list[float | None]] = {}
    for pupil, iris in (("3.5", 473), ("3.6", 468)):
        xs = []
        for view in views:
            px = _pixel_of(view, raw[pupil][1])
            xs.append(None if px is None else float(px[0]))
        at_x[iris] = xs
    for k, rule in rules.items():
        if rule.at in ("x:473", "x:468"):
            got = place(k, at_x)
            if got is not None:
                raw[k] = got
    # 5c. midline points onto the symmetry plane, where the skin is mirror-symmetric about the plane
    # between the pupils (the detector's midline wanders by a few mm; the mesh's does not)
    skin_v = np.unique(faces[skin].ravel()) if skin.any() else np.arange(len(v))
    mid_tol = _midline_tolerance(local[skin_v], fr.es)
    on_mid = np.zeros(len(v), dtype=bool)
    on_mid[skin_v] = np.abs(local[skin_v, 0]) < (mid_tol if mid_tol is not None else 0.03 * fr.es)
    if mid_tol is not None:
        for k in rules:
            if k in raw and _side(k) == 0 and k not in ("3.5", "3.6"):
                tri, p, src = raw[k]
                q = (p - fr.origin) @ fr.rot.T
                idx = np.flatnonzero(on_mid & (np.linalg.norm(local - q, axis=1) < 0.1 * fr.es))
                if idx.size:
                    d = np.linalg.norm(local[idx, 1:] - q[1:], axis=1)
                    j = int(idx[np.argmin(d)])
                    raw[k] = (-1 - j, v[j], src + "+midline")
    # 5d. refinements on the mesh, in the face frame
    for k, rule in rules.items():
        if rule.refine and k in raw:
            tri, p, src = raw[k]
            q = (p - fr.origin) @ fr.rot.T
            near = np.linalg.norm(local - q, axis=1) < rule.radius_es * fr.es
            if _side(k) == 0:
                near &= on_mid
            idx = np.flatnonzero(near)
            if idx.size:
                j = int(idx[np.argmax(local[idx, 2])] if rule.refine == "front" else idx[np.argmin(local[idx, 1])])
                raw[k] = (-1 - j, v[j], src + f"+{rule.refine}")
    # the midline profile: midline vertices the views see whose surface faces along the midline plane (not
    # a nostril's inner wall, which the band can reach on a coarse mesh)
    seen = np.zeros(len(v), dtype=bool)
    for view in views:
        seen[faces[np.unique(view.triangle[view.triangle >= 0])].ravel()] = True
    vn = np.zeros_like(v)
    for c in range(3):
        np.add.at(vn, faces[:, c], tri_n)
    vn_x = np.abs(vn @ fr.ex) / np.maximum(np.linalg.norm(vn, axis=1), 1e-30)
    profile = on_mid & seen & (vn_x < 0.5)
    # 5e. along the midline profile, where the mesh is symmetric: the nose base 9.15 is the bottom of the
    # hollow between the nose tip and the upper lip (where the columella meets the lip), the chin 2.1 the bottom of
    # the chin's curve (walking from the detected point the way the profile goes down, to where it turns)
    if mid_tol is not None and {"9.3", "8.1", "9.15"} <= raw.keys():
        tip, lip = ((raw[k][1] - fr.origin) @ fr.rot.T for k in ("9.3", "8.1"))
        base = _deepest(local, profile, tip, lip, 0.01 * fr.es)
        if base is not None:
            raw["9.15"] = (-1 - base, v[base], raw["9.15"][2] + "+profile")
    if "2.1" in raw:
        q = (raw["2.1"][1] - fr.origin) @ fr.rot.T
        reach = 0.3 * fr.es
        # (the chin's underside is not seen from the views: any midline skin facing along the plane)
        near = (on_mid & (vn_x < 0.5) & (np.linalg.norm(local - q, axis=1) < reach)
                & (local[:, 1] < q[1] + 0.05 * fr.es))
        chin = _walk_down(local, near, q, 0.01 * fr.es, reach, 0.003 * fr.es)
        if chin is not None:
            raw["2.1"] = (-1 - chin, v[chin], raw["2.1"][2] + "+profile")
    # 5f. the nostril borders 9.1 / 9.2 where the nose's wing meets the cheek: walking outward from the
    # detected point across the front of the face at its height, the foot of the wing's side (the profile's
    # sharpest concave turn); the detector reads the nostril's edge in the picture, which on a wing that
    # bulges forward lies well in front of and inside that
    seen_f = np.zeros(len(v), dtype=bool)
    seen_f[faces[np.unique(views[0].triangle[views[0].triangle >= 0])].ravel()] = True
    for k in ("9.1", "9.2"):
        if k in raw:
            foot = _alar_foot(local, seen_f & skin_verts, (raw[k][1] - fr.origin) @ fr.rot.T, _side(k), fr.es)
            if foot is not None:
                raw[k] = (-1 - foot, v[foot], raw[k][2] + "+alar")
    # 5g. on a mirror-symmetric skin, each left/right pair as one point and its mirror image (the mean of
    # the left point and the right one mirrored): the detector's left and right readings differ by its
    # noise, the mesh's two sides do not
    if mid_tol is not None:
        from scipy.sparse import coo_matrix
        from scipy.spatial import cKDTree

        from facecore.template import mirror_fdp

        sv = np.flatnonzero(skin_verts)
        tree = cKDTree(local[sv])
        flip = np.array([-1.0, 1.0, 1.0])
        e0 = faces.ravel()
        e1 = faces[:, [1, 2, 0]].ravel()
        adj = coo_matrix((np.ones(len(e0)), (e0, e1)), shape=(len(v), len(v))).tocsr()
        adj = adj + adj.T

        def vertex(k: str) -> int:
            tri, p, _ = raw[k]
            if tri < 0:
                return -1 - tri
            return int(faces[tri][int(np.argmin(np.linalg.norm(v[faces[tri]] - p, axis=1)))])

        for k in list(raw):
            m = mirror_fdp(k)
            if _side(k) != 1 or m not in raw or k in ("3.5", "3.6"):
                continue
            ql = (raw[k][1] - fr.origin) @ fr.rot.T
            qr = flip * ((raw[m][1] - fr.origin) @ fr.rot.T)
            mean = 0.5 * (ql + qr)
            # the vertex nearest the mean among those joined to either reading through the surface inside
            # a ball round the mean: the mean of two points on a lip may lie nearer the other lip, across
            # the parting line
            ball = skin_verts & (np.linalg.norm(local - mean, axis=1) < 0.5 * np.linalg.norm(ql - qr) + 0.02 * fr.es)
            near = np.zeros(len(v), dtype=bool)
            near[[vertex(k), int(sv[tree.query(qr)[1]])]] = True
            for _ in range(200):
                grown = near | ((np.asarray(adj @ near.astype(np.float64)).ravel() > 0) & ball)
                if grown.sum() == near.sum():
                    break
                near = grown
            cand = np.flatnonzero(near & skin_verts)
            jl = int(cand[np.argmin(np.linalg.norm(local[cand] - mean, axis=1))])
            jr = int(sv[tree.query(flip * local[jl])[1]])
            raw[k] = (-1 - jl, v[jl], raw[k][2] + "+mirror")
            raw[m] = (-1 - jr, v[jr], raw[m][2] + "+mirror")
    points: dict[str, int | F64] = {}
    positions: dict[str, F64] = {}
    source: dict[str, str] = {}
    for k, (tri, p, src) in raw.items():
        if tri < 0:  # already a vertex (refined)
            j = -1 - tri
        else:
            corners = faces[tri]
            j = int(corners[int(np.argmin(np.linalg.norm(v[corners] - p, axis=1)))])
        points[k], positions[k], source[k] = j, v[j], src
    # 6. pupils without eyeballs: on the iris centre's ray at the lid margins' depth
    for pupil, up, lo in (("3.5", "3.1", "3.3"), ("3.6", "3.2", "3.4")):
        if up not in positions or lo not in positions:
            continue
        lid = 0.5 * (positions[up] + positions[lo])
        front = views[0]
        d_pupil = float((raw[pupil][1] - front.eye) @ -front.direction)
        d_lid = float((lid - front.eye) @ -front.direction)
        if d_pupil - d_lid > 0.08 * fr.es or d_pupil - d_lid < -0.15 * fr.es:
            ray = raw[pupil][1] - front.eye
            ray /= np.linalg.norm(ray)
            t = d_lid / float(ray @ -front.direction)
            est = front.eye + t * ray
            points[pupil], positions[pupil], source[pupil] = est, est, "estimated (no eyeball)"
    return Detection(points, positions, source, "")


def _wall_nearest(v: F64, mask: NDArray[np.bool_], p: F64, eye: F64, ball: F64, es: float) -> int | None:
    """The vertex of ``mask`` nearest the points ``ball`` (an eyeball's vertices) among those on the line
    of sight from ``eye`` through ``p`` (within 2 % of an eye separation of it) and on the same piece of
    surface as ``p``: from ``p`` deeper along the line while the next vertex is within 5 % of an eye
    separation (a gap: the line has left the wall, into a socket behind it)."""
    from scipy.spatial import cKDTree

    ray = (p - eye) / np.linalg.norm(p - eye)
    rel = v - p
    t = rel @ ray
    perp = np.linalg.norm(rel - np.outer(t, ray), axis=1)
    idx = np.flatnonzero(mask & (perp < 0.02 * es) & (t > -0.05 * es) & (t < 0.3 * es))
    if not idx.size:
        return None
    idx = idx[np.argsort(t[idx])]
    start = int(np.argmin(np.abs(t[idx])))
    stop = start
    while stop + 1 < len(idx) and t[idx[stop + 1]] - t[idx[stop]] < 0.05 * es:
        stop += 1
    wall = idx[: stop + 1]
    d, _ = cKDTree(ball).query(v[wall])
    return int(wall[int(np.argmin(d))])


def _alar_foot(local: F64, mask: NDArray[np.bool_], q: F64, side: int, es: float) -> int | None:
    """The foot of the nose wing's side on the horizontal slice of the face (frame ``local`` (V, 3), the
    vertices ``mask``) through ``q``: outward (``side`` +1: +x) from ``q`` over a fifth of an eye separation,
    the front-most surface per 2 % of an eye separation, and the vertex where its slope turns most sharply
    from falling to level (None where it does not fall)."""
    step = 0.02 * es
    band = mask & (np.abs(local[:, 1] - q[1]) < step)
    x = side * local[:, 0]
    prof = _bins(np.c_[x, local[:, 1:]], band, 0, 2, float(side * q[0]), float(side * q[0]) + 0.2 * es, step,
                 largest=True)
    if len(prof) < 5:
        return None
    px, pz = x[prof], local[prof, 2]
    slope = np.diff(pz) / np.maximum(np.diff(px), 1e-12)
    turn = slope[1:] - slope[:-1]  # > 0 where a fall levels off
    i = int(np.argmax(turn))
    if turn[i] <= 0 or slope[i] > -0.5:  # no steep side to come down from
        return None
    return int(prof[i + 1])


def _bins(local: F64, mask: NDArray[np.bool_], along: int, value: int, lo: float, hi: float, step: float,
          largest: bool) -> list[int]:
    """The profile of the vertices ``mask`` in the face frame ``local`` (V, 3): per bin of ``step`` along
    axis ``along`` from ``lo`` to ``hi`` (either order), the vertex with the largest (or smallest) coordinate
    ``value``; empty bins are left out."""
    out = []
    n = max(1, int(abs(hi - lo) / step))
    edges = np.linspace(lo, hi, n + 1)
    idx = np.flatnonzero(mask)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = idx[(local[idx, along] >= min(a, b)) & (local[idx, along] < max(a, b))]
        if sel.size:
            out.append(int(sel[np.argmax(local[sel, value]) if largest else np.argmin(local[sel, value])]))
    return out


def _deepest(local: F64, mask: NDArray[np.bool_], a: F64, b: F64, step: float) -> int | None:
    """The vertex of the profile of ``mask`` (face frame ``local`` (V, 3); the front-most vertex per
    ``step`` of height, so nothing inside a nostril) farthest behind the chord from ``a`` to ``b`` in the
    midline plane (y, z), between their heights: the bottom of the hollow between two points of a profile;
    None where nothing lies behind it."""
    idx = np.array(_bins(local, mask, 1, 2, float(a[1]), float(b[1]), step, largest=True), dtype=np.int64)
    if not idx.size:
        return None
    t = (b[1:] - a[1:]) / max(float(np.linalg.norm(b[1:] - a[1:])), 1e-30)
    n = np.array([-t[1], t[0]])  # the chord's normal in (y, z)
    if n[1] > 0:  # pointing backward (-z)
        n = -n
    depth = (local[idx, 1:] - a[1:]) @ n
    j = int(np.argmax(depth))
    return int(idx[j]) if depth[j] > 0 else None


def _walk_down(local: F64, mask: NDArray[np.bool_], q: F64, tol: float, reach: float, rise: float
               ) -> int | None:
    """The bottom of a profile under the chin: the lowest vertex (face frame y) per bin of depth (z) among
    ``mask`` (within ``reach`` of ``q``, bins of ``tol``), walked from ``q``'s depth each way to where it
    rises again by more than ``rise`` (near the reach's edge the mask itself cuts the profile off higher
    up: no turn there);
    where it does not turn, the point where it turns from facing forward to facing down; None where
    neither is found."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return None
    z = local[idx, 2]
    z0 = float(q[2])
    prof_back = _bins(local, mask, 2, 1, z0, float(z.min()) - tol, tol, largest=False)
    prof_front = _bins(local, mask, 2, 1, z0, float(z.max()) + tol, tol, largest=False)
    best: int | None = None
    ends: list[tuple[int | None, bool]] = []
    for prof in (prof_back, prof_front):
        low: int | None = None
        turned = False
        for j in prof:
            if np.linalg.norm(local[j] - q) > reach - 3 * tol:
                break
            if low is None or local[j, 1] < local[low, 1]:
                low = j
            elif local[j, 1] > local[low, 1] + rise:  # it turns: the bottom of the curve
                turned = True
                break
        ends.append((low, turned))
    start = prof_back[0] if prof_back else None
    for low, turned in ends:
        # a turn at the very start counts only where the profile rises both ways from it
        if (turned and low is not None and (low != start or all(t and lo == start for lo, t in ends))
                and (best is None or local[low, 1] < local[best, 1])):
            best = low
    if best is None:
        # no lowest point: the chin's underside runs on down into the neck. Its bottom is then where the
        # profile, walked back from the front of the chin, turns from facing more forward than down to
        # facing more down than forward (falls less than it recedes)
        prof = _bins(local, mask, 2, 1, float(z.max()) + tol, float(z.min()) - tol, tol, largest=False)
        for a, b in zip(prof[:-1], prof[1:], strict=False):
            if np.linalg.norm(local[b] - q) > reach - 3 * tol:
                break
            dz = abs(float(local[a, 2] - local[b, 2]))
            if dz > 0 and float(local[a, 1] - local[b, 1]) < dz:
                return a
    return best


def _midline_tolerance(local: F64, es: float) -> float | None:
    """How near the plane x = 0 of the face frame a vertex counts as on the midline (mesh units), where the
    skin ``local`` (n, 3, face frame) is mirror-symmetric about that plane (its mirror image lies within 1 %
    of an eye separation of itself, median); None where it is not."""
    from scipy.spatial import cKDTree

    sample = local[:: max(1, len(local) // 4000)]
    tree = cKDTree(local)
    d, _ = tree.query(sample * np.array([-1.0, 1.0, 1.0]))
    if float(np.median(d)) > 0.01 * es:
        return None
    # the band must hold a vertex of each midline ring: half the typical edge, at least
    d_nn, _ = tree.query(sample, k=2)
    return max(0.6 * float(np.median(d_nn[:, 1])), 1e-4 * es)


def _combine(k: str, rule: Rule, views: list, found: list[F64 | None], tri_n: F64,  # type: ignore[type-arg]
             allowed: NDArray[np.bool_] | None, at_x: dict[int, list[float | None]] | None = None
             ) -> tuple[int, F64, str] | None:
    """One FDP from the views its policy allows: (triangle, point, source). ``at_x``: landmark -> per
    view an image x that stands for the landmark's in a rule ``at`` "x:I" (the pupil's, once known)."""
    cands: list[tuple[int, F64, float, str]] = []
    side = _side(k)
    for n_view, (view, lm) in enumerate(zip(views, found, strict=True)):
        if lm is None:
            continue
        yaw = view.yaw_deg
        if yaw != 0.0 and (rule.policy == "front" or side == 0 or np.sign(yaw) != side):
            continue
        xs = {i: float(x) for i, xv in (at_x or {}).items() if (x := xv[n_view]) is not None}
        hit = _lift(view, lm, rule_xy(rule, lm, xs, view.image), view.eye, allowed)
        if hit is None:
            continue
        tri, p = hit
        cands.append((tri, p, _facing(tri_n, tri, view.direction) ** 2, "front" if yaw == 0 else f"yaw{yaw:+.0f}"))
    if not cands:
        return None
    if len(cands) == 1:
        return cands[0][0], cands[0][1], cands[0][3]
    # Views disagreeing by much more than the lifting error: one of them hit another surface; keep the
    # one that sees the point most squarely.
    best = max(cands, key=lambda c: c[2])
    pts = np.array([c[1] for c in cands])
    w = np.array([c[2] for c in cands])
    mean = (w[:, None] * pts).sum(axis=0) / max(w.sum(), 1e-12)
    spread = np.linalg.norm(pts - best[1], axis=1).max()
    if spread > 0.0 and spread > _agree_limit(views):
        return best[0], best[1], best[3]
    # the triangle nearest the mean among the candidates'
    j = int(np.argmin(np.linalg.norm(pts - mean, axis=1)))
    return cands[j][0], mean, "+".join(c[3] for c in cands)


def _agree_limit(views: list) -> float:  # type: ignore[type-arg]
    """How far two views' reading of one point may differ (mesh units): 2 % of the face box's depth."""
    v = views[0]
    return 0.02 * float(np.linalg.norm(v.eye - v.world[v.triangle >= 0].mean(axis=0)))


def _side(k: str) -> int:
    """+1 for the subject's left (odd) points, -1 for the right (even), 0 on the midline."""
    from facecore.template import mirror_fdp

    if mirror_fdp(k) == k:
        return 0
    return 1 if int(k.split(".")[1]) % 2 else -1


def check_points(pos: dict[str, F64], mesh: str) -> None:
    """Sides, order and proportions of detected points (mesh units); raises :class:`MienError` naming the
    first that fails, suggesting --save-landmarks to look and --landmarks to correct."""
    from facecore.template import face_frame

    fr = face_frame(pos)
    q = {k: (p - fr.origin) @ fr.rot.T / fr.es for k, p in pos.items()}
    problems: list[str] = []
    for left, right in (("3.7", "3.8"), ("3.11", "3.12"), ("4.1", "4.2"), ("4.5", "4.6"), ("8.3", "8.4"),
                        ("3.1", "3.2"), ("9.1", "9.2")):
        if left in q and right in q and not q[left][0] > 0 > q[right][0]:
            problems.append(f"{left} / {right} are not on the subject's left / right")
    for outer, inner in (("3.7", "3.11"), ("4.5", "4.1")):
        if outer in q and inner in q and not q[outer][0] > q[inner][0]:
            problems.append(f"{outer} is not outside {inner}")
    order = ["4.1", "3.1", "3.5", "3.3", "9.3", "9.15", "8.1", "2.2", "8.2", "2.1"]
    have = [k for k in order if k in q]
    for a, b in zip(have, have[1:], strict=False):
        if not q[a][1] > q[b][1] - 0.02:
            problems.append(f"{a} is not above {b}")
    if "9.3" in q and not q["9.3"][2] > 0.1:
        problems.append("the nose tip 9.3 is not in front of the eyes")
    checks = [("mouth width 8.3-8.4", "8.3", "8.4", 0, 0.5, 1.3), ("eye-to-chin 3.5-2.1", "3.5", "2.1", 1, 1.2, 2.6),
              ("eye width 3.7-3.11", "3.7", "3.11", 0, 0.25, 0.7)]
    for what, a, b, axis, lo, hi in checks:
        if a in q and b in q:
            r = abs(q[a][axis] - q[b][axis])
            if not lo <= r <= hi:
                problems.append(f"{what} is {r:.2f} eye separations (a face: {lo}-{hi})")
    if problems:
        raise MienError(f"{mesh}: the detected feature points do not look like a face ({problems[0]}"
                        f"{f'; {len(problems) - 1} more' if len(problems) > 1 else ''}); write them with "
                        f"--save-landmarks FILE, correct them and rig with --landmarks FILE")


def save_landmarks(path: str | os.PathLike[str], det: Detection, units: str | None = None,
                   given: dict[str, object] | None = None) -> None:
    """Write the points used as a ``mien/landmarks@1`` file ``--landmarks`` reads (vertex indices; an
    estimated pupil as [x, y, z]), each with where it came from."""
    from facecore.face import fdp_sort_key
    from facecore.yamlio import atomic_write_text

    lines = ["# Feature points found by `mien rig` (MediaPipe Face Mesh on rendered views); correct any and",
             "# rig again with --landmarks this file. Vertex indices are the mesh file's own.",
             "schema: mien/landmarks@1"]
    if units:
        lines.append(f"units: {units}")
    lines.append("points:")
    for k in sorted(det.points, key=fdp_sort_key):
        p = det.points[k]
        val = str(p) if isinstance(p, (int, np.integer)) else "[" + ", ".join(f"{float(x):.6g}" for x in p) + "]"
        lines.append(f'  "{k}": {val}  # {det.source.get(k, "given")}')
    atomic_write_text(path, "\n".join(lines) + "\n")
