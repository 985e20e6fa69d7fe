"""FACS head action units move the head the way their names say, on a real deformation."""

import numpy as np
import pytest

import facecore as fc
from facecore.facs import facs_state


@pytest.mark.parametrize(("code", "axis", "sign"), [("55", 0, +1), ("56", 0, -1), ("51", 0, +1), ("52", 0, -1)])
def test_head_aus_move_the_crown_toward_their_side(synth, code, axis, sign):
    crown = int(np.argmax(synth.rest[:, 1] + (synth.part_mask("skin") - 1) * 10))
    nose = synth.landmarks["9.3"]
    p = fc.deform(synth, facs_state(code))
    probe = crown if code in ("55", "56") else nose  # tilt moves the crown, turn moves the nose
    assert sign * (p[probe, axis] - synth.rest[probe, axis]) > 0.005
