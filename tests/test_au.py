"""``mien au``: a unit from a FACS code, through facecore.facs; the emotion presets agree with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from facecore.facs import EMOTIONS, facs_state
from facecore.units import load_unit

PRESETS = Path(__file__).resolve().parents[1] / "presets"


def test_surprise_from_aus(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "surprise.yaml"
    assert main(["au", "1+2+5B+26", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out} (surprise: AU 1C+2C+5B+26C)"
    u = load_unit(out)
    assert u.name == "surprise" and u.provenance == {"facs": "1+2+5B+26"}
    np.testing.assert_allclose(u.end_state, facs_state("1+2+5B+26"))
    assert u.end_state[fc.INDEX["frontalis_inner_l"]] > 0 and u.end_state[fc.INDEX["jaw_open"]] > 0
    np.testing.assert_array_equal(u.values[0], np.zeros(39))  # ramps from rest
    assert list(u.times) == [0.0, 0.5, 1.0]


def test_options(tmp_path: Path) -> None:
    out = tmp_path / "smile.yaml"
    assert main(["au", "L12", "-o", str(out), "--name", "half_smile", "--intensity", "e", "--ramp", "0.2",
                 "--hold", "0"]) == 0
    u = load_unit(out)
    assert u.name == "half_smile" and list(u.times) == [0.0, 0.2]
    assert u.end_state[fc.INDEX["zygomatic_major_l"]] == pytest.approx(0.3)
    assert u.end_state[fc.INDEX["zygomatic_major_r"]] == 0.0


@pytest.mark.parametrize("args, reason", [
    (["au", "1+2+99"], "AU99 is not mapped"),
    (["au", "1+x"], "'x' is not an action unit"),
    (["au", "12", "--intensity", "Z"], "default intensity 'Z'"),
    (["au", "12", "--ramp", "0"], "--ramp"),
    (["au", "12", "--hold", "-1"], "--hold"),
])
def test_bad_codes_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str],
                                reason: str) -> None:
    out = tmp_path / "x.yaml"
    assert main([*args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert reason in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("emotion", sorted(EMOTIONS))
def test_emotion_presets_agree_with_mien_au(tmp_path: Path, emotion: str) -> None:
    code = EMOTIONS[emotion][0]
    out = tmp_path / f"{emotion}.yaml"
    assert main(["au", code, "-o", str(out)]) == 0
    np.testing.assert_allclose(load_unit(out).end_state, load_unit(PRESETS / f"{emotion}.yaml").end_state,
                               atol=1e-12)
