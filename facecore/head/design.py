"""The built-in head's anatomy: every dimension of the generated head, in metres, SPEC.md axes.

Proportions follow adult anthropometric norms (Farkas, "Anthropometry of the Head and Face", 2nd ed.,
1994; mean of the North American white male and female norms, rounded to the millimetre):

====================================  =========  ====================  ===================
measure (landmarks)                   here (mm)  Farkas male / female  feature points
====================================  =========  ====================  ===================
head width (eu-eu)                    148        152 / 144
head length (g-op)                    194        197 / 185
face height (n-gn)                    118        121 / 112             ~ 9.15 is below n
biocular width (ex-ex)                90         91 / 88               3.7 to 3.8
intercanthal width (en-en)            32         33 / 32               3.11 to 3.12
palpebral fissure length (ex-en)      29         31 / 30
interpupillary distance               64         ~64 (Dodgson 2004)    3.5 to 3.6
nose width (al-al)                    33         35 / 31               9.1 to 9.2 +/- ala
nose height (n-sn)                    52         55 / 50
mouth width (ch-ch)                   51         54 / 50               8.3 to 8.4
upper lip height (sn-sto)             22         22 / 20
lower face height (sn-gn)             68         72 / 64
ear length (sa-sba)                   61         63 / 59
====================================  =========  ====================  ===================

The tests (tests/test_head.py) check the measured head against these ranges. Origin: on the midline at the
height of the pupils, about 6 cm behind the corneas (the ear canals are near z = 0).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

# ---- eyes
EYE_CENTRE = np.array([0.032, 0.0, 0.066])  # left eye; the right is its mirror image
EYE_RADIUS = 0.0120
EYEBALL_RADIUS = 0.0116  # the sclera; EYE_RADIUS is the socket the lids are shaped around
CORNEA_BULGE = 0.0009  # the cornea's rise over the sclera sphere: eyeball + cornea stay inside the lids
IRIS_RADIUS = 0.0060
PUPIL_RADIUS = 0.0020
LID_GAP = 0.0009  # clearance between the eyeball and the inside of the lids
LID_THICKNESS = 0.0030  # >= 2.5-3 mm or marching cubes tears the shell (TECH_NOTES)
# Lid margins as angles (degrees) of elevation seen from the eye centre, and the corner positions.
UPPER_LID_DEG = 20.0  # upper margin covers the top ~1.5 mm of the iris
LOWER_LID_DEG = -26.0  # lower margin at the bottom of the iris
EYE_INNER_X = 0.0145  # en, medial canthus (x)
EYE_OUTER_X = 0.0462  # ex, lateral canthus (x)
OUTER_CANTHUS_RISE = 0.0015  # the outer corner sits a little higher (canthal tilt)

# ---- eyebrows (left): the hair band over the brow ridge, from the medial head to the tail
BROW_X = (0.0135, 0.0520)


def brow_band(x: F64) -> tuple[F64, F64]:
    """Centre height (m, world y) and half-height of the left eyebrow across world x: a full medial head,
    the arch's peak two thirds of the way out, a thin tail (through the brow feature points 4.1, 4.3, 4.5)."""
    u = np.clip((x - BROW_X[0]) / (BROW_X[1] - BROW_X[0]), 0.0, 1.0)
    centre = 0.0205 + 0.0062 * np.sin(np.pi * u ** 0.8) - 0.0012 * u
    half = 0.0034 - 0.0012 * u - 0.0014 * u ** 3
    return centre, half


# ---- mouth
STOMION_Y = -0.067  # the lip parting line at the midline
MOUTH_HALF_WIDTH = 0.0255
SLIT_HALF = 0.0016  # half the lip slit as meshed; closed after meshing (TECH_NOTES: >= 2 voxels)
LIP_CLOSE_GAP = 0.0003  # the gap left between the lips at rest after closing the slit

# ---- jaw (temporomandibular joint, in front of the ear canal) and head pivot (FDP 7.1)
JAW_HINGE = np.array([0.0, -0.018, 0.012])
HEAD_PIVOT = np.array([0.0, -0.062, -0.018])

# ---- the bottom of the neck: the mesh is cut flat here
NECK_BOTTOM_Y = -0.175


def lid_margin_height(x: F64, upper: bool) -> F64:
    """Height (m, relative to the eye centre) of the upper or lower lid margin across the opening of the
    left eye, ``x`` being the world x. An almond: 0 at both corners (the outer one raised), peaking a little
    medial of the pupil for the upper lid and a little lateral for the lower lid (Farkas 1994, fig. 7)."""
    c = EYE_CENTRE
    u = np.clip((x - EYE_INNER_X) / (EYE_OUTER_X - EYE_INNER_X), 0.0, 1.0)  # 0 inner corner, 1 outer
    corner = OUTER_CANTHUS_RISE * u - 0.0005 * (1 - u)
    if upper:
        peak = (c[2] + EYE_RADIUS) * 0 + (EYE_RADIUS + LID_GAP) * np.sin(np.radians(UPPER_LID_DEG))
        shape = np.sin(np.pi * u ** 0.92) ** 0.75
    else:
        peak = (EYE_RADIUS + LID_GAP) * np.sin(np.radians(LOWER_LID_DEG))
        shape = np.sin(np.pi * u ** 1.1) ** 0.85
    out: F64 = corner + peak * shape
    return out

# ---- teeth: an arch x = a sin t, z = z0 - b (1 - cos t) (Bonwill-Hawley-like), teeth placed by arc length.
UPPER_ARCH = (0.0265, 0.034)  # a, b
LOWER_ARCH = (0.0235, 0.032)
UPPER_INCISAL_Y = STOMION_Y - 0.0028  # upper incisal edge, below the lip line: shows when the lips part
UPPER_INCISOR_Z = 0.0800  # labial face of the upper central incisors at the edge
OVERBITE = 0.0015  # in occlusion the lower incisal edges sit this far above the upper ones ...
OVERJET = 0.0036  # ... and this far behind their labial face (clear of the upper incisors' lingual face)
# (name, mesiodistal width, crown height, labio-lingual thickness) from the midline back, upper and lower
# (rounded textbook crown sizes, Wheeler's Dental Anatomy).
UPPER_TEETH = [("i1", 0.0086, 0.0105, 0.0070), ("i2", 0.0066, 0.0090, 0.0062), ("c", 0.0076, 0.0100, 0.0080),
               ("p1", 0.0070, 0.0082, 0.0090), ("p2", 0.0068, 0.0076, 0.0090), ("m1", 0.0100, 0.0072, 0.0110)]
LOWER_TEETH = [("i1", 0.0054, 0.0090, 0.0060), ("i2", 0.0059, 0.0092, 0.0062), ("c", 0.0069, 0.0100, 0.0076),
               ("p1", 0.0070, 0.0082, 0.0078), ("p2", 0.0071, 0.0080, 0.0082), ("m1", 0.0110, 0.0075, 0.0105)]
JAW_OPEN_DEG = 16.0  # jaw_open = 1: incisors ~ 27 mm apart, about two fingers
# The lower arch is modelled in occlusion and then opened by this much, so jaw_open = -0.3 (the clench)
# brings the teeth to touching and no further (SPEC.md section 1: jaw_open in [-0.3, 1]).
REST_OPENING_DEG = 0.3 * JAW_OPEN_DEG + 0.5

# ---- eyelashes (left eye): clumps rooted along the front edge of each lid margin, from near the inner
# corner to the outer one; longest a little lateral of the middle (upper ~ 8-10 mm, lower ~ 4-6 mm), the
# upper ones curling up and the lower ones down (Thibaut et al. 2010, "Human eyelash characterization").
UPPER_LASHES = 26  # clumps along the upper margin (a real lid has ~ 100-150 lashes, in clumps of 3-5)
LOWER_LASHES = 14
UPPER_LASH_MM = (4.0, 8.0)  # length at the ends, in the middle
LOWER_LASH_MM = (2.0, 4.0)
UPPER_LASH_CURL_DEG = 45.0  # how far the upper lashes turn up from their root to their tip
LOWER_LASH_CURL_DEG = 20.0
LASH_ROOT_HALF_WIDTH = 0.00050  # along the margin: neighbouring roots overlap into one dark lash line
LASH_ROOT_HALF_THICK = 0.00011
