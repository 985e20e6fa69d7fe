"""`mien compose`, `mien segment`, `mien validate`, `mien info`: exit codes and one-line errors, in process."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import facecore as fc
from app.cli import main
from app.resources import presets_dir

P = presets_dir()


def _err_lines(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line]


def test_compose_add_mul_seq(tmp_path, capsys):
    out = tmp_path / "ho.yaml"
    assert main(["compose", "add", str(P / "happy.yaml"), str(P / "vowel_o.yaml"), "-o", str(out)]) == 0
    u = fc.load_unit(out)
    assert np.array_equal(u.values, fc.load_unit(P / "happy_o.yaml").values)
    assert u.provenance == {"add": ["happy", "vowel_o"]}
    half = tmp_path / "half.yaml"
    assert main(["compose", "mul", "0.5", "happy", "-o", str(half)]) == 0  # a preset by name
    z = fc.INDEX["zygomatic_major_l"]
    assert fc.load_unit(half).end_state[z] == pytest.approx(0.5 * fc.load_unit(P / "happy.yaml").end_state[z])
    s = tmp_path / "s.yaml"
    assert main(["compose", "seq", "happy", "sad", "blink", "-o", str(s), "--transition", "0.2"]) == 0
    assert fc.load_unit(s).provenance == {"seq": ["happy", "sad", "blink"], "transition": 0.2}
    assert "s.yaml" in capsys.readouterr().out


def test_compose_add_different_times_exit_2_one_line_unless_resample(tmp_path, capsys):
    out = tmp_path / "x.yaml"
    assert main(["compose", "add", "happy", "yawn", "-o", str(out)]) == 2
    err = _err_lines(capsys)
    assert len(err) == 1 and "time sequences differ" in err[0] and "3 keys" in err[0]
    assert not out.exists()
    assert main(["compose", "add", "happy", "yawn", "-o", str(out), "--resample"]) == 0
    assert fc.load_unit(out).duration == pytest.approx(2.5)


@pytest.mark.parametrize("argv, text", [
    (["compose", "mul", "-1", "happy", "-o", "{o}"], "must be > 0"),
    (["compose", "mul", "2", "{tmp}/nope.yaml", "-o", "{o}"], "no such file"),
    (["compose", "seq", "happy", "-o", "{o}"], "at least two"),
    (["segment", "{tmp}/nope.yaml", "-o", "{tmp}/d"], "no such file"),
    (["info", "{tmp}/nope.yaml"], "no such file"),
])
def test_user_errors_are_one_line_exit_2(tmp_path, capsys, argv, text):
    argv = [a.format(tmp=tmp_path, o=tmp_path / "o.yaml") for a in argv]
    assert main(argv) == 2
    err = _err_lines(capsys)
    assert len(err) == 1 and err[0].startswith("mien: ") and text in err[0], err


def test_segment_writes_units(tmp_path, capsys):
    s = tmp_path / "s.yaml"
    assert main(["compose", "seq", "happy", "sad", "vowel_o", "-o", str(s)]) == 0
    d = tmp_path / "parts"
    assert main(["segment", str(s), "-o", str(d)]) == 0
    files = sorted(d.glob("*.yaml"))
    assert [f.name for f in files] == [f"happy_sad_vowel_o_0{i}.yaml" for i in (1, 2, 3)]
    assert "3 unit(s)" in capsys.readouterr().out
    assert np.array_equal(fc.load_unit(files[1]).end_state, fc.load_unit(P / "sad.yaml").end_state)


def test_validate_all_good_and_bad_files(tmp_path, capsys, synth):
    good = sorted(str(p) for p in P.glob("*.yaml"))
    assert main(["validate", *good]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(good) and all(line.endswith("ok (mien/unit@1)") for line in out)
    face = tmp_path / "face.yaml"
    fc.save_face(synth, face)
    bad1 = tmp_path / "bad1.yaml"
    bad1.write_text((P / "happy.yaml").read_text().replace("jaw", "jow").replace("zygomatic_major_l", "zygo"))
    bad2 = tmp_path / "bad2.yaml"
    bad2.write_text("schema: mien/unit@7\n")
    bad3 = tmp_path / "bad3.yaml"
    bad3.write_bytes(b"\xff\xfe\x00garbage: [")
    bad4 = tmp_path / "bad4.yaml"
    bad4.write_text("schema: mien/nothing@1\n")
    clamp = tmp_path / "clamp.yaml"
    doc = yaml.safe_load((P / "happy.yaml").read_text())
    doc["channels"]["zygomatic_major_l"] = doc["channels"]["zygomatic_major_r"] = [0.0, 0.5, 0.5]
    clamp.write_text(yaml.safe_dump(doc, sort_keys=False))
    capsys.readouterr()
    rc = main(["validate", str(P / "happy.yaml"), str(face), str(bad1), str(bad2), str(bad3), str(bad4), str(clamp)])
    assert rc == 2
    cap = capsys.readouterr()
    err = [line for line in cap.err.splitlines() if line]
    problems = [line for line in err if "warning" not in line]
    assert len(problems) == 4
    for f, why in [(bad1, "unknown control"), (bad2, "version 7"), (bad3, ""), (bad4, "no reader for mien/nothing@1")]:
        assert any(str(f) in line and why in line for line in problems), (f, problems)
    assert sum("warning" in line and "clamped" in line for line in err) == 2  # zygomatic l and r
    assert f"{face}: ok (mien/face@1)" in cap.out and f"{clamp}: ok (mien/unit@1)" in cap.out


def test_info(capsys):
    assert main(["info", "yawn"]) == 0
    out = capsys.readouterr().out
    assert "name: yawn" in out and "duration: 2.5 s" in out and "keys: 6" in out
    assert "jaw_open" in out and "0 .. 1" in out and "eyelid_r" in out
    assert main(["info", str(P / "bittersweet.yaml")]) == 0
    out = capsys.readouterr().out
    assert "provenance: {add: [happy, sad]}" in out and "depressor_anguli_l" in out


def test_validate_dispatches_on_schema_to_later_kinds(tmp_path, capsys):
    from app.studio.document import Document, document_to_doc
    from facecore.yamlio import dump_yaml

    studio = tmp_path / "s.studio.yaml"
    studio.write_text(dump_yaml(document_to_doc(Document(None, None, name="x"))))
    bad = tmp_path / "bad.studio.yaml"
    bad.write_text("schema: mien/studio@1\nface: 3\n")
    assert main(["validate", str(studio)]) == 0
    assert "ok (mien/studio@1)" in capsys.readouterr().out
    assert main(["validate", str(bad)]) == 2
    err = _err_lines(capsys)
    assert len(err) == 1 and str(bad) in err[0] and "face" in err[0]
