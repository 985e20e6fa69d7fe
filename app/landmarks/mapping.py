"""MediaPipe Face Mesh landmarks -> MPEG-4 feature points (SPEC.md section 3, read as docs/head.md reads them).

Each FDP is a weighted blend of Face Mesh landmarks in image coordinates (so a point between two landmarks,
like 8.5 halfway along the upper lip's outer contour, lies on the surface once lifted), a view policy
(which rendered views it is taken from), and optionally a refinement on the mesh that finishes a
definition the detector only approximates: the nose tip 9.3 and the chin boss 2.10 are the front-most skin
there, the chin 2.1 the lowest. Indices are by the subject's side: Face Mesh's 263 is the subject's left
outer eye corner (the image's right in a front view); the iris centres (``refine_landmarks``) are 473
(left) and 468 (right). Mien's reading of the corners: 3.7 / 3.8 outer, 3.11 / 3.12 inner (docs/head.md).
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
    lowest)."""

    blend: tuple[tuple[int, float], ...]
    policy: str = "front"
    refine: str | None = None
    radius_es: float = 0.0


def _r(*blend: tuple[int, float] | int, policy: str = "front", refine: str | None = None,
       radius_es: float = 0.0) -> Rule:
    b = tuple((x, 1.0) if isinstance(x, int) else x for x in blend)
    return Rule(b, policy, refine, radius_es)


#: The left-side rules and the midline ones; right-side ones are their mirror images (MIRROR_MP below).
RULES: dict[str, Rule] = {
    # chin and inner lips
    "2.1": _r(152, refine="low", radius_es=0.12),
    "2.2": _r(13),
    "2.3": _r(14),
    "2.6": _r(312, 311),
    "2.8": _r(317, 402),
    "2.10": _r(199, refine="front", radius_es=0.08),
    # eyes: lid margins above / below the iris, corners, lower lid edge, crease
    "3.1": _r(386),
    "3.3": _r(374),
    "3.5": _r(473),
    "3.7": _r(263, policy="side"),
    "3.9": _r(253),
    "3.11": _r(362),
    "3.13": _r(258),
    # brows: inner, middle, outer, halfway between the brow's upper and lower contours
    "4.1": _r(336, 285),
    "4.3": _r(334, 282),
    "4.5": _r(300, 276, policy="side"),
    # cheeks
    "5.1": _r(425, policy="side"),
    "5.3": _r(448, policy="side"),
    # outer lips
    "8.1": _r(0, 11),
    "8.2": _r(17, 15),
    "8.3": _r(291, policy="side"),
    "8.5": _r(267, 269),
    "8.7": _r(405, 314),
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
}


def all_rules() -> dict[str, Rule]:
    """Every FDP the detector places: :data:`RULES` and their mirror images."""
    from facecore.template import mirror_fdp

    out = dict(RULES)
    for k, r in RULES.items():
        m = mirror_fdp(k)
        if m != k:
            out[m] = Rule(tuple((MIRROR_MP[i], w) for i, w in r.blend), r.policy, r.refine, r.radius_es)
    return out
