"""MediaPipe Face Mesh landmarks -> MPEG-4 feature points (SPEC.md section 3, read as docs/head.md reads them).

Each FDP is a weighted blend of Face Mesh landmarks in image coordinates, or, where its definition names a
contour, a place on that contour (8.5 halfway between 8.1 and 8.3 on the upper lip's outer contour, 4.3 the
top of the brow, 3.1 the upper lid margin above the pupil), read from the views its policy allows, and
optionally a refinement on the mesh that finishes a definition the detector only approximates (the nose
tip 9.3 and the chin boss 2.10 are the front-most skin there; :mod:`.auto` adds the geometric ones that
need the face frame: pupils, eye corners, nostril borders, the midline profile's 9.15 and 2.1).

Indices are by the subject's side: Face Mesh's 263 is the subject's left outer eye corner (the image's
right in a front view); the iris centres (``refine_landmarks``) are 473 (left) and 468 (right). Mien's
reading of the corners: 3.7 / 3.8 outer, 3.11 / 3.12 inner (docs/head.md).

The brows are read on Face Mesh's upper brow contour: MPEG-4 4.3 / 4.4 are the brow's uppermost point, and
the 68-point convention the ICT head's hand-placed points follow puts the brow corners on that contour too;
halfway between the upper and lower contours sat 4-10 mm below the hand-placed points on a head drawn
without brow hair.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Where a point is taken from: "front" only the front view; "side" the front view and the yaw view that
#: looks at the point's own side (left points from a camera turned toward +x), averaged by how squarely
#: each sees the surface there.
POLICIES = ("front", "side")


@dataclass(frozen=True)
class Rule:
    """One FDP: ``blend`` ((Face Mesh index, weight), ...) in image coordinates, the view ``policy`` and an
    optional ``refine`` ("front": the most anterior skin within ``radius_es`` eye separations, "low": the
    lowest).

    Where the definition names a contour, ``along`` is that contour (Face Mesh indices in order) and ``at``
    where on it the point lies: "mid" halfway across between the contour's two ends (8.5: midway between 8.1
    and 8.3 on the upper lip's outer contour), "top" its uppermost point (4.3: the top of the brow), or
    "x:I" where it crosses the vertical through landmark I (3.13: the lid crease above the pupil). The
    detection reads the point there; ``blend`` stays the fixed linear stand-in for it (tracking's map,
    :mod:`app.track.layout`, and the fallback where the contour does not span the place).

    ``hair``: the contour that bounds the same feature on its other side (the brow's lower contour). Where
    the picture shows that feature darker than the skin (a brow drawn or textured), an end point ("first",
    "last") is where the dark band ends, if that is short of the detector's end (Face Mesh draws a brow of
    its usual length whatever the face has)."""

    blend: tuple[tuple[int, float], ...]
    policy: str = "front"
    refine: str | None = None
    radius_es: float = 0.0
    along: tuple[int, ...] = ()
    at: str = ""
    hair: tuple[int, ...] = ()


def _r(*blend: tuple[int, float] | int, policy: str = "front", refine: str | None = None,
       radius_es: float = 0.0, along: tuple[int, ...] = (), at: str = "", hair: tuple[int, ...] = ()) -> Rule:
    b = tuple((x, 1.0) if isinstance(x, int) else x for x in blend)
    return Rule(b, policy, refine, radius_es, along, at, hair)


#: Face Mesh contours on the subject's left, each from the midline (or the inner end) outward.
LIP_OUTER_UPPER = (0, 267, 269, 270, 409, 291)
LIP_OUTER_LOWER = (17, 314, 405, 321, 375, 291)
LIP_INNER_UPPER = (13, 312, 311, 310, 415, 308)
LIP_INNER_LOWER = (14, 317, 402, 318, 324, 308)
BROW_UPPER = (336, 296, 334, 293, 300)
BROW_LOWER = (285, 295, 282, 283, 276)
LID_UPPER = (362, 398, 384, 385, 386, 387, 388, 466, 263)
LID_LOWER = (362, 382, 381, 380, 374, 373, 390, 249, 263)
#: The ring of landmarks just outside the lids: above them along the crease, below them along the lower
#: lid's edge.
CREASE = (414, 286, 258, 257, 259, 260, 467)
BELOW_LID = (341, 256, 252, 253, 254, 339, 255)
IRIS = 473


#: The left-side rules and the midline ones; right-side ones are their mirror images (MIRROR_MP below).
RULES: dict[str, Rule] = {
    # chin and inner lips
    "2.1": _r(152),  # finished on the midline profile (auto.py): the bottom of the chin's curve
    "2.2": _r(13),
    "2.3": _r(14),
    "2.6": _r(312, 311, along=LIP_INNER_UPPER, at="mid"),
    "2.8": _r(317, 402, along=LIP_INNER_LOWER, at="mid"),
    "2.10": _r(199, refine="front", radius_es=0.08),
    # eyes: lid margins above / below the iris, corners, lower lid edge, crease
    "3.1": _r(386, along=LID_UPPER, at=f"x:{IRIS}"),
    "3.3": _r(374, along=LID_LOWER, at=f"x:{IRIS}"),
    "3.5": _r(473),
    "3.7": _r(263, policy="side"),
    "3.9": _r(253, along=BELOW_LID, at=f"x:{IRIS}"),
    "3.11": _r(362),
    "3.13": _r(258, along=CREASE, at=f"x:{IRIS}"),
    # brows: inner end, top, outer end of the upper contour (``blend``, for tracking: halfway between the
    # upper and lower contours)
    "4.1": _r(336, 285, along=BROW_UPPER, at="first", hair=BROW_LOWER),
    "4.3": _r(334, 282, along=BROW_UPPER, at="top"),
    "4.5": _r(300, 276, along=BROW_UPPER, at="last", hair=BROW_LOWER),
    # cheeks: 5.1 read halfway between two Face Mesh cheek points (the built-in head's cheek, which the
    # ICT fixture carries over, lies between them; 425 alone sat 5-6 mm low on both heads)
    "5.1": _r(425, policy="side", along=(425, 280), at="mid"),
    "5.3": _r(448, policy="side"),
    # outer lips
    "8.1": _r(0, 11),
    "8.2": _r(17, 15),
    "8.3": _r(291, policy="side"),
    "8.5": _r(267, 269, along=LIP_OUTER_UPPER, at="mid"),
    "8.7": _r(405, 314, along=LIP_OUTER_LOWER, at="mid"),
    # nose
    "9.1": _r(327),
    "9.3": _r(4, refine="front", radius_es=0.08),
    "9.15": _r(2),
}

#: Face Mesh's left/right pairs for the indices RULES uses (subject's left -> right).
MIRROR_MP: dict[int, int] = {
    312: 82, 311: 81, 317: 87, 402: 178, 386: 159, 374: 145, 473: 468, 263: 33, 253: 23, 362: 133, 258: 28,
    336: 107, 285: 55, 334: 105, 282: 52, 300: 70, 276: 46, 425: 205, 448: 228, 291: 61, 267: 37, 269: 39,
    405: 181, 314: 84, 327: 98,
    # the rest of the contours
    0: 0, 17: 17, 13: 13, 14: 14, 270: 40, 409: 185, 321: 91, 375: 146, 310: 80, 415: 191, 318: 88, 324: 95,
    308: 78, 296: 66, 293: 63, 295: 65, 283: 53, 398: 173, 384: 157, 385: 158, 387: 160, 388: 161, 466: 246,
    382: 155, 381: 154, 380: 153, 373: 144, 390: 163, 249: 7, 414: 190, 286: 56, 257: 27, 259: 29, 260: 30,
    467: 247, 341: 112, 256: 26, 252: 22, 254: 24, 339: 110, 255: 25, 280: 50,
}


def all_rules() -> dict[str, Rule]:
    """Every FDP the detector places: :data:`RULES` and their mirror images."""
    from facecore.template import mirror_fdp

    out = dict(RULES)
    for k, r in RULES.items():
        m = mirror_fdp(k)
        if m != k:
            at = f"x:{MIRROR_MP[int(r.at[2:])]}" if r.at.startswith("x:") else r.at
            out[m] = Rule(tuple((MIRROR_MP[i], w) for i, w in r.blend), r.policy, r.refine, r.radius_es,
                          tuple(MIRROR_MP[i] for i in r.along), at, tuple(MIRROR_MP[i] for i in r.hair))
    return out
