"""CSV export/import: one row per frame, one column per control, exact round trip, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from app.export.csv import format_csv, parse_csv, read_csv, write_csv
from facecore.units import load_unit

PRESETS = Path(__file__).resolve().parents[1] / "presets"


def test_roundtrip_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.1, 20))
    v = rng.uniform(fc.LO, fc.HI, (20, 39))
    p = tmp_path / "m.csv"
    write_csv(p, t, v)
    lines = p.read_text().splitlines()
    assert lines[0] == "frame,time," + ",".join(fc.NAMES) and len(lines) == 21
    t2, v2 = read_csv(p)
    assert np.array_equal(t, t2) and np.array_equal(v, v2)


def test_subset_of_columns_in_any_order() -> None:
    t, v = parse_csv("jaw_open,time\n0.5,0\n1.0,0.5\n")
    assert list(t) == [0.0, 0.5]
    assert v[:, fc.INDEX["jaw_open"]].tolist() == [0.5, 1.0] and np.count_nonzero(v) == 2


def test_cli_export_import(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "yawn.csv"
    assert main(["export", "yawn", "-o", str(out)]) == 0
    assert "76 frames at 30 fps" in capsys.readouterr().out
    back = tmp_path / "yawn.yaml"
    assert main(["import", str(out), "-o", str(back)]) == 0
    u, u2 = load_unit(PRESETS / "yawn.yaml"), load_unit(back)
    assert u2.name == "yawn" and u2.n_keys == 76
    np.testing.assert_array_equal(u2.values, u.sample(u2.times))
    assert main(["export", "happy", "-o", str(tmp_path / "h.csv"), "--fps", "4"]) == 0
    assert len((tmp_path / "h.csv").read_text().splitlines()) == 1 + 5


@pytest.mark.parametrize("text, where, reason", [
    ("", "line 1", "empty"),
    ("frame,jaw_open\n0,1\n", "line 1", "no 'time' column"),
    ("time,jaw_opne\n0,1\n", "line 1, column 2", "unknown control 'jaw_opne' (did you mean 'jaw_open'?)"),
    ("time,jaw_open,jaw_open\n0,1,1\n", "line 1, column 3", "appears twice"),
    ("time,jaw_open\n", "line 1", "no rows"),
    ("time,jaw_open\n0,1\n0.5\n", "line 3", "1 fields, the header has 2"),
    ("time,jaw_open\n0,wide\n", "line 2, column 2 (jaw_open)", "'wide' is not a finite number"),
    ("time,jaw_open\n0,1\n\n0,0.5\n", "line 4, column 1 (time)", "0.0 does not increase on 0.0"),
    ("time,jaw_open\ninf,1\n", "line 2, column 1 (time)", "not a finite number"),
])
def test_malformed_csv_fails_in_one_line(tmp_path: Path, text: str, where: str, reason: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(fc.FileFormatError) as e:
        read_csv(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {where}: ") and reason in msg and "\n" not in msg, msg


def test_cli_import_malformed_csv_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "bad.csv"
    p.write_bytes(b"time,jaw_open\n0,\xff\n")
    assert main(["import", str(p), "-o", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mien: {p}: ") and err.count("\n") == 1


def test_cli_import_clamps_with_a_warning(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "wide.csv"
    p.write_text(format_csv([0.0, 1.0], np.full((2, 39), 500.0)))
    assert main(["import", str(p), "-o", str(tmp_path / "w.yaml")]) == 0
    assert "clamped" in capsys.readouterr().err
    np.testing.assert_array_equal(load_unit(tmp_path / "w.yaml").values[0], fc.HI)
