"""Write the preset units in presets/ (deterministic: same code, same bytes).

    .venv/bin/python scripts/make_presets.py [--out presets] [--check]

``--check`` writes nothing and exits 1 if any file in the folder differs from what this script makes
(the test suite runs it so the committed presets never drift from their definitions).

What it makes (docs/units.md has the table):

- the paper's seven (SPEC.md section 6): happy, sad, vowel_o (one frame each, forward kinematics), yawn
  (taught: keys at 0.75, 1.25, 1.5, 2.25, 2.5 s), and the composites happy_o = ADD(happy, vowel_o),
  sad_o = ADD(sad, vowel_o), bittersweet = ADD(happy, sad), made with facecore.add;
- the six basic emotions from their FACS prototypes (facecore.facs.EMOTIONS);
- blink, and the visemes rest A E I O U M/B/P F/V L W (viseme_<x>.yaml).

One-frame expressions are units that ramp from rest with the muscle profile (0.5 s) and hold the pose
(0.5 s): see facecore.units.pose_unit. Visemes use a speech-rate ramp (0.12 s) and hold (0.08 s).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import facecore as fc
from facecore.compose import add
from facecore.facs import EMOTIONS, facs_unit
from facecore.units import Unit, pose_unit, unit_to_doc
from facecore.yamlio import atomic_write_text, dump_yaml

ROOT = Path(__file__).resolve().parent.parent

# The paper's one-frame expressions (section 4 of the paper, SPEC.md section 6), with the controls it names.
HAPPY = {  # zygomatic major (mouth corners up) and frontalis (brows up), fig. 4
    "frontalis_inner_l": 0.07, "frontalis_inner_r": 0.07, "frontalis_outer_l": 0.1, "frontalis_outer_r": 0.1,
    "zygomatic_major_l": 0.3, "zygomatic_major_r": 0.3,
}
# Sad, fig. 5: the paper names corrugator (brows together), lids partly closed, nasalis and depressor anguli
# oris (corners down). Those alone lower and knit the brows, FACS 4, the anger brow: a blind panel read
# them as anger (docs/units.md). The inner brow raise of the sadness prototype (FACS 1+4+15) lifts the
# knitted brows' inner ends into the sad slant, so frontalis_inner joins and the corrugator eases.
SAD = {
    "frontalis_inner_l": 0.3, "frontalis_inner_r": 0.3, "corrugator_l": 0.2, "corrugator_r": 0.2,
    "eyelid_l": 0.25, "eyelid_r": 0.25, "nasalis_l": 0.1, "nasalis_r": 0.1,
    "depressor_anguli_l": 0.35, "depressor_anguli_r": 0.35,
}
VOWEL_O = {"jaw_open": 0.5, "orbicularis_oris": 1.0}  # jaw and orbicularis oris, fig. 6

# Visemes: mouth shapes for speech (a common 10-shape set; the lips, jaw and tongue controls only).
VISEME_RAMP, VISEME_HOLD = 0.12, 0.08
VISEMES: dict[str, tuple[str, dict[str, float]]] = {
    "rest": ("viseme rest: mouth closed, relaxed (silence)", {}),
    "a": ("viseme A as in 'father': jaw wide open", {"jaw_open": 0.7, "depressor_labii_l": 0.05,
                                                      "depressor_labii_r": 0.05}),
    "e": ("viseme E as in 'bed': jaw half open, lips spread", {
        "jaw_open": 0.25, "risorius_l": 0.15, "risorius_r": 0.15, "zygomatic_major_l": 0.05,
        "zygomatic_major_r": 0.05}),
    "i": ("viseme I as in 'see': teeth nearly together, lips spread wide", {
        "jaw_open": 0.1, "risorius_l": 0.25, "risorius_r": 0.25, "zygomatic_major_l": 0.08,
        "zygomatic_major_r": 0.08}),
    "o": ("viseme O as in 'go': jaw open, lips rounded", {"jaw_open": 0.45, "orbicularis_oris": 0.9}),
    "u": ("viseme U as in 'boot': lips rounded and pushed forward", {"jaw_open": 0.25, "orbicularis_oris": 1.0}),
    "mbp": ("viseme M/B/P: lips pressed together", {
        "jaw_open": -0.05, "orbicularis_oris": 0.3, "mentalis_l": 0.1, "mentalis_r": 0.1}),
    "fv": ("viseme F/V: lower lip under the upper teeth", {
        "jaw_open": 0.06, "mentalis_l": 0.25, "mentalis_r": 0.25, "levator_labii_l": 0.12,
        "levator_labii_r": 0.12}),
    "l": ("viseme L: mouth open, tongue tip up at the palate", {"jaw_open": 0.3, "tongue_raise": 1.0}),
    "w": ("viseme W as in 'way': tight pucker", {"jaw_open": 0.12, "orbicularis_oris": 1.0}),
}


def yawn() -> Unit:
    """The paper's taught yawn (fig. 7), preceded by the rest state at 0 s so the unit starts from rest.

    The paper's five keys are fitted piecewise linearly (eq. 5); the lead-in from rest uses the muscle
    profile.
    """
    times = [0.0, 0.75, 1.25, 1.5, 2.25, 2.5]
    values = np.zeros((len(times), fc.N_CONTROLS))
    values[:, fc.INDEX["jaw_open"]] = [0.0, 0.4, 0.8, 0.95, 1.0, 0.0]
    for lid in ("eyelid_l", "eyelid_r"):
        values[:, fc.INDEX[lid]] = [0.0, 0.0, 1.0, 1.0, 1.0, 0.0]
    return Unit(times, values, ["muscle", "linear", "linear", "linear", "linear"], name="yawn",
                description="yawn, taught (the paper's fig. 7): keys at 0.75, 1.25, 1.5, 2.25, 2.5 s")


def blink() -> Unit:
    """A blink: lids shut in 0.1 s (a fast contraction), open again by 0.3 s (a slower relaxation)."""
    values = np.zeros((3, fc.N_CONTROLS))
    values[1, fc.INDEX["eyelid_l"]] = values[1, fc.INDEX["eyelid_r"]] = 1.0
    return Unit([0.0, 0.1, 0.3], values, "muscle", name="blink", description="blink (FACS 45): lids shut and open")


def presets() -> dict[str, Unit]:
    """Every preset by file stem, in a fixed order."""
    out: dict[str, Unit] = {}
    out["happy"] = pose_unit(fc.from_mapping(HAPPY), "happy", "happy (the paper's fig. 4): mouth corners up, brows up")
    out["sad"] = pose_unit(fc.from_mapping(SAD), "sad", "sad (the paper's fig. 5): brows drawn together, "
                           "their inner ends up, lids half closed, nose sides tight, mouth corners down")
    out["vowel_o"] = pose_unit(fc.from_mapping(VOWEL_O), "vowel_o",
                               "vowel O (the paper's fig. 6): jaw open, lips rounded")
    out["yawn"] = yawn()
    for name, (a, b) in {"happy_o": ("happy", "vowel_o"), "sad_o": ("sad", "vowel_o"),
                         "bittersweet": ("happy", "sad")}.items():
        u = add(out[a], out[b], name=name)
        u.description = {"happy_o": "happy O: ADD(happy, vowel_o), the paper's composite",
                         "sad_o": "sad O: ADD(sad, vowel_o), the paper's composite",
                         "bittersweet": "bittersweet (悲喜交加): ADD(happy, sad), the paper's composite"}[name]
        out[name] = u
    for name, (code, desc) in EMOTIONS.items():
        out[name] = facs_unit(code, name, desc)
    out["blink"] = blink()
    for key, (desc, controls) in VISEMES.items():
        stem = f"viseme_{key}"
        out[stem] = pose_unit(fc.from_mapping(controls), stem, desc, ramp=VISEME_RAMP, hold=VISEME_HOLD,
                              provenance={"viseme": key.upper() if key != "rest" else "rest"})
    return out


def texts() -> dict[str, str]:
    return {f"{stem}.yaml": dump_yaml(unit_to_doc(u)) for stem, u in presets().items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "presets"), help="folder to write (default: presets/)")
    ap.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 on a difference")
    args = ap.parse_args(argv)
    out = Path(args.out)
    bad = 0
    for fname, text in texts().items():
        p = out / fname
        if args.check:
            if not p.is_file() or p.read_text(encoding="utf-8") != text:
                print(f"make_presets: {p} differs from its definition", file=sys.stderr)
                bad += 1
        else:
            atomic_write_text(p, text)
    if not args.check:
        print(f"wrote {len(texts())} presets to {out}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
