"""The studio document: named commands, undo/redo, gestures, evaluation and files. No window needed."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.studio.document import (
    COMMANDS,
    STUDIO_SCHEMA,
    Document,
    DocumentError,
    Key,
    MuscleProfile,
    document_motion,
    evaluate_keys,
    from_unit,
    load_studio,
    sample_times,
    save_document,
    to_unit,
)
from facecore.errors import FileFormatError
from facecore.units import Unit

ZM_L = "zygomatic_major_l"


def ramp_unit(name: str = "ramp", control: str = "jaw_open", peak: float = 0.5) -> Unit:
    v = np.zeros((2, fc.N_CONTROLS))
    v[1, fc.INDEX[control]] = peak
    return Unit([0.0, 1.0], v, name=name)


# ------------------------------------------------------------------------------------------- commands


def test_controls_set_clamps_and_undo_restores_exactly() -> None:
    doc = Document()
    before = doc.snapshot()
    doc.run("controls.set", values={ZM_L: 0.2, "jaw_open": 5.0})
    assert doc.value(ZM_L) == pytest.approx(0.2)
    assert doc.value("jaw_open") == 1.0  # clamped to its range
    assert doc.dirty and doc.revision > 0
    assert doc.undo() == "controls.set"
    assert doc.snapshot() == before
    assert not doc.dirty
    assert doc.redo() == "controls.set"
    assert doc.value("jaw_open") == 1.0


def test_pose_is_read_only_outside_commands() -> None:
    doc = Document()
    with pytest.raises(ValueError):
        doc.pose[0] = 1.0


def test_noop_command_leaves_no_undo_step() -> None:
    doc = Document()
    assert doc.run("controls.set", values={ZM_L: 0.0}) is None
    assert not doc.history.can_undo()


def test_bad_command_arguments_raise_document_error() -> None:
    doc = Document()
    with pytest.raises(DocumentError, match="unknown control"):
        doc.run("controls.set", values={"zygomatic": 0.1})
    with pytest.raises(DocumentError, match="not a finite"):
        doc.run("controls.set", values={ZM_L: float("nan")})
    with pytest.raises(DocumentError, match="unknown command"):
        doc.run("nope")
    with pytest.raises(DocumentError, match="no key"):
        doc.run("key.delete", refs=[(ZM_L, 1.0)])
    with pytest.raises(DocumentError, match="interpolation"):
        doc.run("key.add", controls=[ZM_L], t=0.0, interp="cubic")
    with pytest.raises(DocumentError, match="intensity"):
        doc.run("clip.add", unit=ramp_unit(), intensity=0.0)
    assert not doc.history.can_undo()


def test_gesture_is_one_undo_step_and_merges() -> None:
    doc = Document()
    doc.run("controls.set", values={"jaw_open": 0.1})
    after_first = doc.snapshot()
    with doc.history.gesture("drag jaw_open"):
        for v in np.linspace(0.1, 0.9, 50):
            doc.run("controls.set", values={"jaw_open": float(v)})
    assert len(doc.history.undo_stack) == 2
    # 50 same-target sets merged into one command
    assert len(doc.history.undo_stack[-1].commands) == 1
    assert doc.undo() == "drag jaw_open"
    assert doc.snapshot() == after_first
    doc.redo()
    assert doc.value("jaw_open") == pytest.approx(0.9)


def test_empty_gesture_leaves_nothing() -> None:
    doc = Document()
    doc.history.begin("click")
    doc.history.end()
    assert not doc.history.can_undo()
    assert not doc.dirty


def test_gesture_with_mixed_commands_reverts_all() -> None:
    doc = Document()
    before = doc.snapshot()
    with doc.history.gesture("teach drag"):
        doc.run("controls.set", values={ZM_L: 0.1})
        doc.run("controls.set", values={ZM_L: 0.2, "zygomatic_major_r": 0.2})
        doc.run("key.add", controls=[ZM_L], t=0.5)
    assert len(doc.history.undo_stack) == 1
    doc.undo()
    assert doc.snapshot() == before


def test_new_command_clears_redo_and_dirty_tracks_saved_point() -> None:
    doc = Document()
    doc.run("controls.set", values={ZM_L: 0.1})
    doc.history.mark_clean()
    assert not doc.dirty
    doc.run("controls.set", values={ZM_L: 0.2})
    assert doc.dirty
    doc.undo()
    assert not doc.dirty  # back at the saved state
    doc.undo()
    assert doc.dirty
    doc.redo()
    assert not doc.dirty
    doc.run("controls.set", values={"jaw_open": 0.3})
    assert not doc.history.can_redo()
    assert doc.dirty


def test_key_add_replaces_key_at_same_time_and_inherits_interp() -> None:
    doc = Document()
    doc.run("controls.set", values={ZM_L: 0.1})
    doc.run("key.add", controls=[ZM_L], t=0.0, interp="muscle")
    doc.run("controls.set", values={ZM_L: 0.2})
    doc.run("key.add", controls=[ZM_L], t=1.0)
    doc.run("key.add", controls=[ZM_L], t=1.0 + 1e-9, values={ZM_L: 0.25})
    ks = doc.keys_of(ZM_L)
    assert [k.t for k in ks] == [0.0, pytest.approx(1.0)]
    assert ks[1].value == 0.25
    assert ks[1].interp == "muscle"  # inherited from the key before it
    assert doc.animated() == [ZM_L]


def test_key_delete_move_set_and_undo_each() -> None:
    doc = Document()
    for t, v in [(0.0, 0.0), (0.5, 0.1), (1.0, 0.3)]:
        doc.run("key.add", controls=[ZM_L, "jaw_open"], t=t, values={ZM_L: v, "jaw_open": v})
    states = [doc.snapshot()]
    doc.run("key.move", refs=[(ZM_L, 0.5), ("jaw_open", 0.5)], dt=0.25)
    assert [k.t for k in doc.keys_of(ZM_L)] == [0.0, 0.75, 1.0]
    states.append(doc.snapshot())
    doc.run("key.set", refs=[(ZM_L, 0.75)], value=0.2, interp="muscle")
    assert doc.keys_of(ZM_L)[1] == Key(0.75, 0.2, "muscle")
    states.append(doc.snapshot())
    doc.run("key.delete", refs=[(ZM_L, 0.0), (ZM_L, 1.0)])
    assert [k.t for k in doc.keys_of(ZM_L)] == [0.75]
    states.append(doc.snapshot())
    doc.run("key.delete", refs=[(ZM_L, 0.75)])
    assert ZM_L not in doc.keys
    for expected in reversed(states):
        doc.undo()
        assert doc.snapshot() == expected
    for _ in states:
        doc.redo()
    assert ZM_L not in doc.keys


def test_key_move_onto_other_key_replaces_it_and_stops_at_zero() -> None:
    doc = Document()
    for t, v in [(0.2, 0.1), (0.6, 0.2), (1.0, 0.3)]:
        doc.run("key.add", controls=[ZM_L], t=t, values={ZM_L: v})
    doc.run("key.move", refs=[(ZM_L, 0.6)], dt=0.4)
    assert [(k.t, k.value) for k in doc.keys_of(ZM_L)] == [(0.2, 0.1), (pytest.approx(1.0), 0.2)]
    doc.undo()
    doc.run("key.move", refs=[(ZM_L, 0.2), (ZM_L, 0.6)], dt=-5.0)
    assert [k.t for k in doc.keys_of(ZM_L)] == [0.0, pytest.approx(0.4), 1.0]


def test_key_move_in_a_gesture_merges_chained_moves() -> None:
    doc = Document()
    doc.run("key.add", controls=[ZM_L], t=0.5, values={ZM_L: 0.1})
    before = doc.snapshot()
    t = 0.5
    with doc.history.gesture("drag key"):
        for _ in range(10):
            doc.run("key.move", refs=[(ZM_L, t)], dt=0.05)
            t += 0.05
    assert len(doc.history.undo_stack[-1].commands) == 1
    assert doc.keys_of(ZM_L)[0].t == pytest.approx(1.0)
    doc.undo()
    assert doc.snapshot() == before


def test_keys_replace_and_controls_reset() -> None:
    doc = Document()
    doc.run("keys.replace", keys={"jaw_open": [Key(1.0, 2.0), Key(0.0, 0.5)]})
    assert doc.keys_of("jaw_open") == (Key(0.0, 0.5), Key(1.0, 1.0))
    doc.run("controls.set", values={ZM_L: 0.3, "head_yaw": 20.0})
    doc.run("controls.reset", names=[ZM_L])
    assert doc.value(ZM_L) == 0.0 and doc.value("head_yaw") == 20.0
    doc.run("controls.reset")
    assert not doc.pose.any()


def test_clip_commands_and_undo() -> None:
    doc = Document()
    before = doc.snapshot()
    u = ramp_unit()
    doc.run("clip.add", unit=u, start=0.5, intensity=0.5, track=1)
    (c,) = doc.clips
    doc.run("clip.set", uid=c.uid, start=1.0, intensity=2.0, track=2)
    c2 = doc.clip(c.uid)
    assert (c2.start, c2.intensity, c2.track) == (1.0, 2.0, 2)
    assert doc.duration == pytest.approx(2.0)
    doc.run("clip.delete", uids=[c.uid])
    assert doc.clips == ()
    doc.undo()
    doc.undo()
    assert doc.clip(c.uid).start == 0.5
    doc.undo()
    assert doc.snapshot() == before


def test_profile_and_rename_and_face_set() -> None:
    doc = Document()
    doc.run("profile.set", epsilon=0.3)
    assert doc.profile == MuscleProfile(0.3, MuscleProfile().sigma1, MuscleProfile().sigma2)
    with pytest.raises(DocumentError):
        doc.run("profile.set", epsilon=1.5)
    doc.run("doc.rename", name="smile")
    assert doc.name == "smile"
    face = object()
    doc.run("face.set", face=face, face_path="/x/face.yaml")
    assert doc.face is face and doc.face_path == "/x/face.yaml"
    doc.undo()
    assert doc.face is None and doc.face_path is None
    doc.undo()
    doc.undo()
    assert doc.snapshot() == Document().snapshot()


def test_every_command_is_registered_under_its_own_name() -> None:
    doc = Document()
    doc.run("key.add", controls=[ZM_L], t=0.0, values={ZM_L: 0.1})
    assert doc.history.undo_stack[-1].commands[0].name == "key.add"
    assert {"controls.set", "key.add", "key.delete", "key.move", "clip.add"} <= set(COMMANDS)


def test_undo_limit_drops_oldest() -> None:
    doc = Document()
    doc.history.limit = 5
    for i in range(10):
        doc.run("controls.set", values={ZM_L: 0.01 * (i + 1)})
    assert len(doc.history.undo_stack) == 5
    while doc.undo():
        pass
    assert doc.value(ZM_L) == pytest.approx(0.05)


# ------------------------------------------------------------------------------------------ evaluation


def test_two_linear_keys_midpoint() -> None:
    doc = Document()
    doc.run("key.add", controls=[ZM_L], t=0.0, values={ZM_L: 0.0})
    doc.run("key.add", controls=[ZM_L], t=2.0, values={ZM_L: 0.2})
    assert doc.evaluate(1.0)[fc.INDEX[ZM_L]] == pytest.approx(0.1)
    assert doc.evaluate(-1.0)[fc.INDEX[ZM_L]] == 0.0
    assert doc.evaluate(9.0)[fc.INDEX[ZM_L]] == pytest.approx(0.2)


def test_sync_to_time_moves_animated_controls_only() -> None:
    doc = Document()
    doc.run("controls.set", values={"head_yaw": 10.0})
    doc.run("key.add", controls=["jaw_open"], t=0.0, values={"jaw_open": 0.0})
    doc.run("key.add", controls=["jaw_open"], t=1.0, values={"jaw_open": 1.0})
    rev = doc.revision
    dirty = doc.dirty
    assert doc.sync_to_time(0.25)
    assert doc.value("jaw_open") == pytest.approx(0.25)
    assert doc.value("head_yaw") == 10.0
    assert doc.revision > rev and doc.dirty == dirty
    assert not doc.sync_to_time(0.25)


def test_clips_sum_with_keys_and_clamp() -> None:
    doc = Document()
    doc.run("key.add", controls=["jaw_open"], t=0.0, values={"jaw_open": 0.8})
    doc.run("clip.add", unit=ramp_unit(peak=0.5), start=1.0)
    doc.run("clip.add", unit=ramp_unit(control=ZM_L, peak=0.2), start=0.0, intensity=0.5, track=1)
    r = doc.evaluate(1.5)
    assert r[fc.INDEX["jaw_open"]] == pytest.approx(1.0)  # 0.8 + 0.25 clamped
    assert doc.evaluate(2.0)[fc.INDEX["jaw_open"]] == 1.0  # 0.8 + 0.5 clamped
    assert doc.evaluate(0.5)[fc.INDEX[ZM_L]] == pytest.approx(0.05)
    assert doc.evaluate(0.5)[fc.INDEX["jaw_open"]] == pytest.approx(0.8)  # jaw clip not active yet


def test_sample_times_exact_for_linear_and_even_otherwise() -> None:
    doc = Document()
    doc.run("key.add", controls=[ZM_L], t=0.5, values={ZM_L: 0.1})
    doc.run("key.add", controls=["jaw_open"], t=1.5, values={"jaw_open": 0.5})
    assert list(sample_times(doc)) == [0.0, 0.5, 1.5]
    ts, values = document_motion(doc)
    assert values.shape == (3, fc.N_CONTROLS)
    assert values[2, fc.INDEX["jaw_open"]] == 0.5
    doc.run("key.set", refs=[(ZM_L, 0.5)], interp="muscle")
    doc.run("key.add", controls=[ZM_L], t=1.0, values={ZM_L: 0.2})
    ts = sample_times(doc, fps=10)
    assert len(ts) == 16 and ts[-1] == pytest.approx(1.5)


def test_evaluate_keys_muscle_segment_hits_keys_and_is_monotonic() -> None:
    keys = (Key(0.0, 0.0, "muscle"), Key(1.0, 0.3, "linear"), Key(2.0, 0.1, "muscle"), Key(3.0, 0.2))
    ts = np.linspace(0.0, 3.0, 301)
    v = evaluate_keys(keys, ts, MuscleProfile())
    assert v[0] == pytest.approx(0.0) and v[100] == pytest.approx(0.3) and v[200] == pytest.approx(0.1)
    assert v[300] == pytest.approx(0.2)
    assert np.all(np.diff(v[:101]) >= -1e-12)  # eased rise stays monotonic
    # the eased segment differs from the linear one in between (a bell, not a line)
    assert abs(v[25] - 0.075) > 1e-3
    np.testing.assert_allclose(v[100:201], np.interp(ts[100:201], [1, 2], [0.3, 0.1]), atol=1e-12)


def test_clips_evaluate_like_facecore_timeline() -> None:
    from facecore.compose import Clip, Timeline

    doc = Document()
    a, b = ramp_unit(peak=0.6), ramp_unit(control=ZM_L, peak=0.3)
    doc.run("clip.add", unit=a, start=0.25, intensity=0.5)
    doc.run("clip.add", unit=b, start=0.5, track=1)
    ref = Timeline([Clip(a, 0.25, 0.5, 0), Clip(b, 0.5, 1.0, 1)])
    for t in np.linspace(0, 2, 17):
        np.testing.assert_allclose(doc.evaluate(float(t)), ref.evaluate(float(t)), atol=1e-12)


# ------------------------------------------------------------------------------------------ units, files


def test_to_unit_and_from_unit_round_trip() -> None:
    doc = Document()
    doc.run("controls.set", values={"head_yaw": 12.0})
    doc.run("key.add", controls=[ZM_L], t=0.0, values={ZM_L: 0.0})
    doc.run("key.add", controls=[ZM_L], t=0.8, values={ZM_L: 0.25})
    u = to_unit(doc, name="smile")
    assert isinstance(u, Unit) and u.name == "smile"
    assert list(u.times) == [0.0, 0.8]
    assert u.values[1, fc.INDEX[ZM_L]] == 0.25 and u.values[0, fc.INDEX["head_yaw"]] == 12.0
    back = from_unit(u)
    assert back.keys_of(ZM_L) == (Key(0.0, 0.0), Key(0.8, 0.25))
    assert back.value("head_yaw") == 12.0 and "head_yaw" not in back.keys
    for t in (0.0, 0.3, 0.8, 1.5):
        np.testing.assert_allclose(back.evaluate(t), doc.evaluate(t), atol=1e-12)
    assert not back.dirty and not back.history.can_undo()


def test_from_unit_keeps_muscle_segments() -> None:
    from facecore.units import pose_unit

    u = pose_unit(fc.from_mapping({ZM_L: 0.2, "jaw_open": 0.4}), "smile_o")
    doc = from_unit(u)
    assert doc.keys_of(ZM_L)[0].interp == "muscle"
    for t in np.linspace(0, u.end, 9):
        np.testing.assert_allclose(doc.evaluate(float(t)), u.sample(float(t)), atol=1e-12)


def test_save_reopen_compare(tmp_path) -> None:
    doc = Document(name="scene")
    doc.run("controls.set", values={"head_roll": -5.0, ZM_L: 0.1})
    doc.run("key.add", controls=["jaw_open"], t=0.0, values={"jaw_open": 0.2}, interp="muscle")
    doc.run("key.add", controls=["jaw_open"], t=1.25, values={"jaw_open": 0.7})
    doc.run("profile.set", sigma2=0.35)
    doc.run("clip.add", unit=ramp_unit("ramp", ZM_L, 0.2), start=0.5, intensity=0.75, track=2)
    path = tmp_path / "scene.yaml"
    save_document(doc, path)
    assert doc.path == path and not doc.dirty
    text = path.read_text()
    assert text.startswith(f"schema: {STUDIO_SCHEMA}")
    back = load_studio(path)
    doc.sync_to_time(0.0)
    assert back.snapshot() == doc.snapshot()
    for t in (0.0, 0.6, 1.1, 2.0):
        np.testing.assert_array_equal(back.evaluate(t), doc.evaluate(t))
    # saving again gives the same bytes: stable order, exact floats
    save_document(back, tmp_path / "again.yaml")
    assert (tmp_path / "again.yaml").read_text() == text


@pytest.mark.parametrize("text, field", [
    ("schema: mien/unit@1\n", "schema"),
    ("schema: mien/studio@9\n", "schema"),
    ("schema: mien/studio@1\npose: {smile: 1}\n", "pose.smile"),
    ("schema: mien/studio@1\nkeys: {jaw_open: [[0, x]]}\n", "keys.jaw_open[0].value"),
    ("schema: mien/studio@1\nkeys: {jaw_open: [[1, 0.1], [0.5, 0.2]]}\n", "keys.jaw_open[1]"),
    ("schema: mien/studio@1\nkeys: {jaw_open: [[0, 0.1, cubic]]}\n", "keys.jaw_open[0]"),
    ("schema: mien/studio@1\nprofile: {epsilon: 2}\n", "profile"),
    ("schema: mien/studio@1\nclips: [{start: 0, unit: 3}]\n", "clips[0].unit"),
    ("schema: mien/studio@1\nclips: [{start: -1, unit: {schema: mien/unit@1, times: [0], channels: {}}}]\n",
     "clips[0]"),
    ("[1, 2\n", "line"),
])
def test_bad_files_raise_one_line_errors(tmp_path, text: str, field: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(FileFormatError) as e:
        load_studio(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and field in msg


# ------------------------------------------------------------------------------ random command sequences

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as hst  # noqa: E402

_CTRL = hst.sampled_from(["jaw_open", ZM_L, "head_yaw", "eyelid_l"])
_TIME = hst.sampled_from([0.0, 0.25, 0.5, 1.0, 1.5])


def _apply_random(doc: Document, op: tuple) -> None:
    kind = op[0]
    try:
        if kind == "set":
            doc.run("controls.set", values={op[1]: op[2]})
        elif kind == "key":
            doc.run("key.add", controls=[op[1]], t=op[2], interp=op[3])
        elif kind == "delete":
            ks = doc.keys_of(op[1])
            if ks:
                doc.run("key.delete", refs=[(op[1], ks[op[2] % len(ks)].t)])
        elif kind == "move":
            ks = doc.keys_of(op[1])
            if ks:
                doc.run("key.move", refs=[(op[1], ks[0].t)], dt=op[2])
        elif kind == "clip":
            doc.run("clip.add", unit=ramp_unit(peak=0.3), start=op[2], intensity=0.5 + op[3], track=op[4])
        elif kind == "gesture":
            with doc.history.gesture("drag"):
                for v in (0.01, 0.02, op[2]):
                    doc.run("controls.set", values={op[1]: v})
    except DocumentError:
        pass


_OPS = hst.one_of(
    hst.tuples(hst.just("set"), _CTRL, hst.floats(-100, 100)),
    hst.tuples(hst.just("key"), _CTRL, _TIME, hst.sampled_from(["linear", "muscle"])),
    hst.tuples(hst.just("delete"), _CTRL, hst.integers(0, 5)),
    hst.tuples(hst.just("move"), _CTRL, hst.floats(-1, 1)),
    hst.tuples(hst.just("clip"), _CTRL, _TIME, hst.floats(0, 1), hst.integers(0, 2)),
    hst.tuples(hst.just("gesture"), _CTRL, hst.floats(0, 0.3)),
)


@settings(max_examples=60, deadline=None)
@given(hst.lists(_OPS, min_size=1, max_size=12))
def test_random_commands_undo_to_start_and_redo_to_end(ops: list) -> None:
    doc = Document()
    states = [doc.snapshot()]
    for op in ops:
        n = len(doc.history.undo_stack)
        _apply_random(doc, op)
        if len(doc.history.undo_stack) > n:
            states.append(doc.snapshot())
    final = doc.snapshot()
    assert len(doc.history.undo_stack) == len(states) - 1
    for expected in reversed(states[:-1]):
        doc.undo()
        assert doc.snapshot() == expected
    assert not doc.dirty and doc.undo() is None
    while doc.redo():
        pass
    assert doc.snapshot() == final
    # every state is a valid one: keys sorted and in range, pose in range
    for name, ks in doc.keys.items():
        ts = [k.t for k in ks]
        assert ts == sorted(ts) and all(t >= 0 for t in ts)
        i = fc.INDEX[name]
        assert all(fc.LO[i] <= k.value <= fc.HI[i] for k in ks)
    assert np.all(doc.pose >= fc.LO) and np.all(doc.pose <= fc.HI)
