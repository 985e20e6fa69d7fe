"""The studio's app state and file handling without a window: playback, stepping, keying, autosave and
recovery, opening units and documents, recent files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("imgui_bundle")  # app.studio.app imports it (no window is opened here)

import facecore as fc  # noqa: E402
from app.studio import app as studio  # noqa: E402
from app.studio import paths  # noqa: E402
from app.studio.document import Document, load_studio, save_document  # noqa: E402
from app.studio.state import STEP_FPS, StudioState  # noqa: E402


@pytest.fixture(autouse=True)
def user_dirs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MIEN_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("MIEN_DATA_DIR", str(tmp_path / "data"))
    return tmp_path


@pytest.fixture(scope="module")
def face() -> fc.Face:
    return fc.synthetic_face(n_lat=24, n_lon=32)


def keyed_state(face: fc.Face) -> StudioState:
    st = StudioState(Document(face, None))
    st.doc.run("key.add", controls=["jaw_open"], t=0.0, values={"jaw_open": 0.0})
    st.doc.run("key.add", controls=["jaw_open"], t=2.0, values={"jaw_open": 1.0})
    return st


def test_playback_ticks_loops_and_stops(face: fc.Face) -> None:
    st = keyed_state(face)
    st.toggle_play()
    t0 = st.play.last_tick
    st.tick(t0 + 0.5)
    assert st.play.time == pytest.approx(0.5)
    assert st.doc.value("jaw_open") == pytest.approx(0.25)
    st.play.speed = 2.0
    st.tick(t0 + 1.5)  # 1 s more at 2x -> 2.5 s -> loops to 0.5
    assert st.play.time == pytest.approx(0.5)
    st.play.loop = False
    st.tick(t0 + 2.5)
    assert st.play.time == pytest.approx(2.0) and not st.play.playing
    # playing again from the end restarts at 0
    st.toggle_play()
    assert st.play.time == 0.0 and st.play.playing


def test_step_and_scrub_drop_live_edits_of_animated_controls(face: fc.Face) -> None:
    st = keyed_state(face)
    st.set_time(1.0)
    st.doc.run("controls.set", values={"jaw_open": 0.9, "head_yaw": 10.0})
    st.step(1)
    assert st.play.time == pytest.approx(1.0 + 1.0 / STEP_FPS)
    assert st.doc.value("jaw_open") == pytest.approx(0.5 + 0.5 / STEP_FPS)  # back on the curve
    assert st.doc.value("head_yaw") == 10.0  # not animated: the pose keeps it
    st.step(-100)
    assert st.play.time == 0.0


def test_keyable_controls_are_animated_or_away_from_rest(face: fc.Face) -> None:
    st = keyed_state(face)
    st.doc.run("controls.set", values={"zygomatic_major_l": 0.1})
    assert st.keyable_controls() == ["zygomatic_major_l", "jaw_open"]


def test_current_state_adds_clips(face: fc.Face) -> None:
    from facecore.units import pose_unit

    st = StudioState(Document(face, None))
    st.doc.run("controls.set", values={"jaw_open": 0.2})
    st.doc.run("clip.add", unit=pose_unit(fc.from_mapping({"jaw_open": 0.3}), "o"), start=0.0)
    st.set_time(st.doc.clips[0].end)
    assert st.current_state()[fc.INDEX["jaw_open"]] == pytest.approx(0.5)
    np.testing.assert_allclose(st.positions(), fc.deform(face, st.current_state()))


def test_error_becomes_a_message(face: fc.Face) -> None:
    st = StudioState(Document(face, None))
    assert st.run("controls.set", values={"nope": 1.0}) is None
    assert len(st.popups) == 1 and "unknown control" in st.popups[0].text


def test_autosave_and_recover(face: fc.Face, user_dirs: Path) -> None:
    st = keyed_state(face)
    st.doc.run("controls.set", values={"head_roll": 3.0})
    assert studio.autosave(st, force=True)
    assert paths.autosave_path().exists()
    assert not studio.autosave(st, force=True)  # nothing changed since
    saved = st.doc.snapshot()
    # a new session finds the autosave and recovers it
    st2 = StudioState(Document(face, None))
    assert studio.recover(st2)
    assert st2.doc.snapshot() == saved
    assert st2.doc.dirty, "recovered work is unsaved work"
    studio.remove_autosave()
    assert not paths.autosave_path().exists()


def test_autosave_waits_and_skips_clean_documents(face: fc.Face) -> None:
    st = StudioState(Document(face, None))
    assert not studio.autosave(st, force=True)  # clean: nothing to save
    st.doc.run("controls.set", values={"jaw_open": 0.5})
    assert not studio.autosave(st, now=st.autosave_time + 1.0)  # too soon
    assert studio.autosave(st, now=st.autosave_time + studio.AUTOSAVE_SECONDS + 1.0)


def test_save_names_the_file_and_marks_clean(face: fc.Face, tmp_path: Path) -> None:
    st = keyed_state(face)
    assert studio.save(st, tmp_path / "scene")
    p = tmp_path / "scene.mien.yaml"
    assert p.exists() and st.doc.path == p and not st.doc.dirty
    assert paths.load_recent()[0] == str(p.resolve())
    assert load_studio(p).snapshot() == st.doc.snapshot()


def test_save_into_missing_folder_is_a_message(face: fc.Face, tmp_path: Path) -> None:
    st = keyed_state(face)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert not studio.save(st, blocker / "sub" / "scene.yaml")
    assert st.popups and "cannot save" in st.popups[0].text
    assert st.doc.dirty


def test_open_unit_and_document_and_bad_file(face: fc.Face, tmp_path: Path) -> None:
    from app.resources import presets_dir
    from facecore.units import load_unit

    st = StudioState(Document(face, None))
    assert studio.open_path(st, presets_dir() / "yawn.yaml")
    yawn = load_unit(presets_dir() / "yawn.yaml")
    assert st.doc.path is None and st.doc.face is face  # imported: saving asks for a path
    for t in (0.0, 1.0, 1.6, 2.5):
        np.testing.assert_allclose(st.doc.evaluate(t), yawn.sample(t), atol=1e-12)
    doc = Document(face, None)
    doc.run("controls.set", values={"jaw_open": 0.3})
    save_document(doc, tmp_path / "d.yaml")
    assert studio.open_path(st, tmp_path / "d.yaml")
    assert st.doc.value("jaw_open") == pytest.approx(0.3) and st.doc.path == tmp_path / "d.yaml"
    before = st.doc.snapshot()
    for bad, text in ((tmp_path / "missing.yaml", "no such file"), (tmp_path, "folder")):
        assert not studio.open_path(st, bad)
        assert text in st.popups[-1].text
    (tmp_path / "junk.yaml").write_bytes(b"\xff\xfe\x00garbage: [")
    assert not studio.open_path(st, tmp_path / "junk.yaml")
    assert st.doc.snapshot() == before  # a bad file changes nothing


def test_guard_unsaved_asks_first(face: fc.Face) -> None:
    st = keyed_state(face)
    studio.guard_unsaved(st, "new")
    assert st.popups[-1].kind == "unsaved" and st.doc.keys  # nothing lost yet
    st.popups.clear()
    st.doc.history.mark_clean()
    studio.guard_unsaved(st, "new")
    assert not st.popups and not st.doc.keys


def test_recent_list_is_deduplicated_and_survives_junk(tmp_path: Path) -> None:
    for name in ("a", "b", "a"):
        paths.add_recent(tmp_path / f"{name}.yaml")
    assert [Path(p).name for p in paths.load_recent()] == ["a.yaml", "b.yaml"]
    paths.recent_path().write_text("{not json")
    assert paths.load_recent() == []


def test_export_csv_and_gltf(face: fc.Face, tmp_path: Path) -> None:
    from app.export.csv import read_csv
    from app.export.gltf import read_gltf

    st = keyed_state(face)
    assert studio.export(st, tmp_path / "m.csv")
    times, values = read_csv(tmp_path / "m.csv")
    np.testing.assert_allclose(times, [0.0, 2.0])
    assert values[1, fc.INDEX["jaw_open"]] == pytest.approx(1.0)
    assert studio.export(st, tmp_path / "m.glb")
    anim = read_gltf(tmp_path / "m.glb")
    assert anim is not None
    # the skinned file plays the document: the jaw open at its last key, as Mien deforms it
    from app.export.skinned import read_skinned

    player = read_skinned(tmp_path / "m.glb")
    want = fc.deform(face, st.doc.evaluate(2.0))[player.source]
    assert np.abs(player.positions(2.0) - want).max() < 0.5e-3
    assert "skinning error" in st.status
    assert not studio.export(st, tmp_path / "m.obj")
    assert "export" in st.popups[-1].text
