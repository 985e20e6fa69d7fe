"""The readers and writers under the command line, pinned where the robustness fixes were made: YAML
(numbers, keys, encodings, devices), atomic saves (errors, permissions), time and sample limits, mesh and
landmark checks, teach targets, FAP and CSV limits."""

from __future__ import annotations

import os
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import facecore as fc
from facecore.errors import FileFormatError, MienError, OutputError
from facecore.motion import MAX_SAMPLES, MAX_TIME, Motion, uniform_times
from facecore.yamlio import (
    atomic_write_text,
    check_output_folder,
    check_output_path,
    dump_yaml,
    load_yaml_text,
    read_file_bytes,
)

# --- YAML -------------------------------------------------------------------------------------------


def test_yaml_12_floats_and_float_like_keys() -> None:
    doc = load_yaml_text("a: 1e-5\nb: 2.5e3\nc: 1.0e5\nd: .5E1\ne: 1\nf: '1e5'\n2.10: x\n2.1: y\n")
    assert doc["a"] == 1e-5 and doc["b"] == 2500.0 and doc["c"] == 1e5 and doc["d"] == 5.0
    assert doc["e"] == 1 and isinstance(doc["e"], int) and doc["f"] == "1e5"
    assert doc["2.10"] == "x" and doc["2.1"] == "y"  # FDP 2.10 is not the chin 2.1
    # Strings that now read as numbers are quoted on the way out: the round trip is exact.
    data = {"name": "1e5", "id": "2.10", "v": [1e-5, 1e300, "3E2"]}
    assert load_yaml_text(dump_yaml(data)) == data


def test_yaml_refuses_duplicate_keys_and_huge_integers() -> None:
    with pytest.raises(FileFormatError, match=r"f.yaml: line 3, column 3: key 'jaw_open' is given twice"):
        load_yaml_text("channels:\n  jaw_open: [0]\n  jaw_open: [1]\n", "f.yaml")
    with pytest.raises(FileFormatError, match=r"line 1, column 5: the integer .* is too large"):
        load_yaml_text("a: [" + "9" * 30 + "]", "f.yaml")
    assert load_yaml_text(f"a: {2**63 - 1}")["a"] == 2**63 - 1
    # merge keys may legitimately repeat a key
    assert load_yaml_text("b: &b {x: 1}\nd:\n  <<: *b\n  x: 2\n")["d"] == {"x": 2}


def test_yaml_bytes_encodings_and_binary() -> None:
    doc = {"schema": "mien/unit@1", "name": "é"}
    text = dump_yaml(doc)
    assert load_yaml_text(text.encode("utf-16")) == doc
    assert load_yaml_text(b"\xef\xbb\xbf" + text.encode()) == doc
    with pytest.raises(FileFormatError, match=r"f.yaml: byte 26: not UTF-8 text"):
        load_yaml_text("schema: mien/unit@1\nn: caf\xe9\n".encode("latin-1"), "f.yaml")
    with pytest.raises(FileFormatError, match=r"f.png: this is a picture"):
        load_yaml_text(b"\x89PNG\r\n", "f.png")
    with pytest.raises(FileFormatError, match=r"line 2: contains a NUL byte"):
        load_yaml_text("a: 1\nb: \x00\n", "f.yaml")


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_read_refuses_devices_and_folders(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match="not a regular file"):
        read_file_bytes("/dev/zero")  # would otherwise read forever
    with pytest.raises(FileFormatError, match="is a folder"):
        read_file_bytes(tmp_path)
    with pytest.raises(FileFormatError, match="no such file"):
        read_file_bytes(tmp_path / "nope.yaml")


def test_schema_errors_say_what_the_file_is(tmp_path: Path) -> None:
    for name, text, reason in [("a.yaml", "", "the file is empty"), ("a.fap", "2.1 x 25 1\n", "MPEG-4 FAP file"),
                               ("a.obj", "v 0 0 0\n", "mesh file"), ("b.yaml", "[1, 2]", "got a list"),
                               ("c.yaml", "just words", "got a line of text")]:
        (tmp_path / name).write_text(text)
        with pytest.raises(FileFormatError, match=reason):
            fc.load_unit(tmp_path / name)


# --- atomic saves -----------------------------------------------------------------------------------


def test_errors_stay_on_one_line() -> None:
    e = FileFormatError("f.yaml", "channels.a\nb", "unknown control")
    assert str(e) == "f.yaml: channels.a\\nb: unknown control"
    assert len(str(MienError("x\r\ny\u2028z")).splitlines()) == 1


def test_output_error_is_one_line_and_an_oserror(tmp_path: Path) -> None:
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(OutputError, match="folder.yaml: is a folder") as e:
        atomic_write_text(tmp_path / "folder.yaml", "x")
    assert isinstance(e.value, OSError) and isinstance(e.value, MienError) and "\n" not in str(e.value)
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="cannot create folder"):
        atomic_write_text(tmp_path / "file" / "a.yaml", "x")
    with pytest.raises(OutputError, match="empty"):
        atomic_write_text("", "x")


def test_atomic_write_keeps_permissions(tmp_path: Path) -> None:
    p = tmp_path / "a.yaml"
    atomic_write_text(p, "one")
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o666 & ~umask  # not mkstemp's 0600
    os.chmod(p, 0o604)
    atomic_write_text(p, "two")
    assert p.read_text() == "two" and stat.S_IMODE(os.stat(p).st_mode) == 0o604


def test_check_output_path_and_folder(tmp_path: Path) -> None:
    assert check_output_path(tmp_path / "a.png") == tmp_path / "a.png"
    with pytest.raises(OutputError, match="does not exist"):
        check_output_path(tmp_path / "missing" / "a.png")
    with pytest.raises(OutputError, match="is a folder"):
        check_output_path(tmp_path)
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(OutputError, match="is not a folder"):
        check_output_path(tmp_path / "f.txt" / "a.png")
    assert check_output_folder(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # checked, not made
    with pytest.raises(OutputError, match="exists and is not a folder"):
        check_output_folder(tmp_path / "f.txt")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_output_folder(tmp_path / "f.txt" / "sub")
    assert list(tmp_path.iterdir()) == [tmp_path / "f.txt"]  # no probe left behind


# --- time -------------------------------------------------------------------------------------------


def test_sampling_and_time_limits() -> None:
    with pytest.raises(MienError, match="samples, more than"):
        uniform_times(0.0, 2.5, 1e9)
    assert len(uniform_times(0.0, 1.0, MAX_SAMPLES - 10)) == MAX_SAMPLES - 9
    with pytest.raises(MienError, match=r"within \+-1e\+06 s: times\[1\] = 1e\+08"):
        Motion([0.0, 1e8], np.zeros((2, 39)))
    with pytest.raises(MienError, match=r"times\[1\] = 1\.0 after 1\.0"):  # plain numbers, not np.float64(...)
        Motion([1.0, 1.0], np.zeros((2, 39)))
    m = Motion([0.0, 0.5], np.stack([np.zeros(39), np.full(39, 0.1)]), "muscle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning for a far-off instant
        assert np.array_equal(m.sample(1e308), m.values[-1]) and np.array_equal(m.sample(-1e308), m.values[0])
    with pytest.raises(MienError, match="transition"):
        fc.seq(m, fc.Unit([0.0], np.full((1, 39), 0.05)), transition=MAX_TIME * 2)


def test_save_unit_refuses_what_load_unit_would(tmp_path: Path) -> None:
    u = fc.Unit([0.0], np.zeros((1, 39)), name="  ")
    with pytest.raises(MienError, match="name that is not blank"):
        fc.save_unit(u, tmp_path / "u.yaml")
    assert not (tmp_path / "u.yaml").exists()


def test_unit_and_segment_limits(tmp_path: Path) -> None:
    p = tmp_path / "u.yaml"
    p.write_text("schema: mien/unit@1\nname: x\ntimes: [0, 1.0e+300]\nchannels: {}\n")
    with pytest.raises(FileFormatError, match=r"u.yaml: times\[1\]: 1e\+300 s is beyond"):
        fc.load_unit(p)
    from facecore.segment import segment

    u = fc.load_unit(Path(__file__).resolve().parents[1] / "presets" / "happy.yaml")
    with pytest.raises(MienError, match="fps must be a positive number"):
        segment(u, fps=0)


# --- meshes and landmarks ---------------------------------------------------------------------------


def test_load_mesh_refuses_clearly(tmp_path: Path) -> None:
    from facecore.meshio import load_mesh

    (tmp_path / "d.obj").mkdir()
    (tmp_path / "e.obj").write_text("")
    (tmp_path / "g.obj").write_bytes(bytes(range(128, 256)) * 20)
    (tmp_path / "m.xyz").write_text("1 2 3\n")
    for name, reason in [("d.obj", "is a folder"), ("e.obj", "the file is empty"), ("g.obj", "corrupt"),
                         ("m.xyz", "not a mesh format"), ("x.obj", "no such file")]:
        with pytest.raises(FileFormatError, match=reason) as e:
            load_mesh(tmp_path / name)
        assert str(e.value).startswith(str(tmp_path / name)) and "\n" not in str(e.value)


def test_landmarks_are_checked(tmp_path: Path, synth: fc.Face) -> None:
    from facecore.meshio import check_landmarks, prepare, read_landmarks
    from facecore.template import REQUIRED

    p = tmp_path / "lm.yaml"
    p.write_text("schema: mien/landmarks@1\npoints: {'8.3': 4}\ncolour: red\n")
    with pytest.raises(FileFormatError, match="colour: unknown field"):
        read_landmarks(p)
    p.write_text("schema: mien/landmarks@1\npoints: {'8.3': 4, '13.1': 5}\n")
    with pytest.raises(FileFormatError, match=r"points\.13\.1: not an MPEG-4 feature point"):
        read_landmarks(p)
    p.write_text("schema: mien/landmarks@1\npoints: {2.10: 4, 2.1: 5}\n")  # unquoted ids keep their text
    assert read_landmarks(p)[0] == {"2.10": 4, "2.1": 5}
    with pytest.raises(FileFormatError, match="points: missing required feature points: 2.2, 2.3"):
        check_landmarks(p)
    # A point given as [x, y, z] far from every vertex is not snapped silently.
    pts: dict[str, object] = {k: i for i, k in enumerate(REQUIRED)}
    pts["9.3"] = np.array([0.0, 0.0, 5.0])
    with pytest.raises(MienError, match=r"lm: points\.9\.3: \[0, 0, 5\] is .* from the nearest vertex"):
        prepare(np.asarray(synth.rest), synth.faces, pts, where="lm")  # type: ignore[arg-type]


# --- teach, FAP, CSV --------------------------------------------------------------------------------


def test_teach_file_limits(tmp_path: Path) -> None:
    from facecore.teach import load_teach, teach_face

    def doc(points: str, t: str = "0.0", face: str = "") -> Path:
        p = tmp_path / "t.yaml"
        p.write_text(f"schema: mien/teach@1\n{face}keyframes:\n  - t: {t}\n    points: {points}\n")
        return p

    with pytest.raises(FileFormatError, match=r"points\.8\.3: 1e\+300 m from the origin"):
        load_teach(doc("{'8.3': [1.0e+300, 0, 0]}"))
    with pytest.raises(FileFormatError, match=r"keyframes\[0\]\.t: .* is beyond"):
        load_teach(doc("{'8.3': [0, 0, 0]}", t="1.0e+7"))
    spec = load_teach(doc("{'8.3': [0, 0, 0]}", face="face: nowhere.yaml\n"))
    with pytest.raises(FileFormatError, match=r"t.yaml: face: .*nowhere.yaml: no such file"):
        teach_face(spec)


def test_fap_and_csv_time_limits() -> None:
    from app.export.csv import parse_csv
    from facecore.fap import parse_fap

    mask = " ".join(["0"] * 68)
    with pytest.raises(FileFormatError, match=r"f.fap: line 1: 2 frames at 1e-09 fps last 1e\+09 s"):
        parse_fap(f"2.1 x 0.000000001 2\n{mask}\n0\n{mask}\n1\n", "f.fap")
    with pytest.raises(FileFormatError, match=r"f.csv: line 3, column 2 \(time\): 1e\+300 s is beyond"):
        parse_csv("frame,time,jaw_open\n0,0,0\n1,1e300,0.4\n", "f.csv")


# --- fuzz: nothing but the readers' own one-line errors escapes -------------------------------------

_scalars = st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=True),
                     st.text(max_size=8), st.sampled_from(["8.3", "2.10", "t", "points", "mien/teach@1"]))
_docs = st.recursive(_scalars, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                      st.dictionaries(st.one_of(st.text(max_size=6), st.sampled_from(
                                                          ["t", "points", "keyframes", "8.3", "units", "parts"])),
                                                          kids, max_size=4)), max_leaves=12)


def _one_line(fn: object, *args: object) -> None:
    try:
        fn(*args)  # type: ignore[operator]
    except MienError as e:
        assert "\n" not in str(e)


@settings(max_examples=150, deadline=None)
@given(st.one_of(st.binary(max_size=200), st.text(max_size=200)))
def test_fuzz_text_readers(data: bytes | str) -> None:
    from app.export.csv import parse_csv
    from facecore.fap import parse_fap

    _one_line(load_yaml_text, data, "f.yaml")
    _one_line(parse_fap, data, "f.fap")
    _one_line(parse_csv, data, "f.csv")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_docs, _docs)
def test_fuzz_teach_and_landmark_documents(tmp_path: Path, keyframes: object, points: object) -> None:
    from facecore.meshio import read_landmarks
    from facecore.teach import teach_from_doc

    _one_line(teach_from_doc, {"schema": "mien/teach@1", "keyframes": keyframes}, "t.yaml")
    _one_line(teach_from_doc, {"schema": "mien/teach@1", "keyframes": [{"t": 0.0, "points": points}]}, "t.yaml")
    p = tmp_path / "lm.yaml"
    p.write_text(dump_yaml({"schema": "mien/landmarks@1", "points": points}))
    _one_line(read_landmarks, p)


# --- issue 19: nothing Mien writes is refused by its own reader ----------------------------------------

@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(0, 6), fps=st.one_of(st.floats(1e-4, 1e5), st.sampled_from([0.0, 25.0, 1e-300])),
       vals=st.lists(st.floats(-3e9, 3e9), min_size=6 * 68, max_size=6 * 68),
       masks=st.lists(st.booleans(), min_size=6 * 68, max_size=6 * 68))
def test_fap_writer_never_writes_what_the_reader_refuses(tmp_path: Path, n: int, fps: float,
                                                        vals: list[float], masks: list[bool]) -> None:
    from facecore.fap import FapStream, read_fap, write_fap

    mask = np.array(masks).reshape(6, 68)[:n]
    mask[:, :2] = False
    stream = FapStream("x", fps, mask, np.array(vals).reshape(6, 68)[:n])
    out = tmp_path / "s.fap"
    try:
        write_fap(stream, out)
    except MienError as e:
        assert "would not read back" in str(e) and "\n" not in str(e) and not out.exists()
        return
    back = read_fap(out)
    assert back.n_frames == n and np.array_equal(back.mask, stream.mask)
    sent = stream.values[stream.mask]
    assert np.array_equal(back.values[stream.mask], np.copysign(np.floor(np.abs(sent) + 0.5), sent))
    out.unlink()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(times=st.lists(st.floats(-2e6, 2e6), max_size=5), value=st.floats(allow_infinity=True, allow_nan=True))
def test_csv_writer_never_writes_what_the_reader_refuses(tmp_path: Path, times: list[float], value: float) -> None:
    from app.export.csv import read_csv, write_csv

    v = np.zeros((len(times), fc.N_CONTROLS))
    if len(times):
        v[-1, 0] = value
    out = tmp_path / "m.csv"
    try:
        write_csv(out, times, v)
    except MienError as e:
        assert "would not read back" in str(e) and not out.exists()
        return
    t, back = read_csv(out)
    assert np.array_equal(t, np.asarray(times)) and np.array_equal(back, v)
    out.unlink()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ts=st.lists(st.floats(-2e6, 2e6), min_size=1, max_size=4),
       xyz=st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3),
       fdp=st.sampled_from(["8.3", "2.1", "12.1", "3.5"]), name=st.text(max_size=5))
def test_teach_writer_never_writes_what_the_reader_refuses(tmp_path: Path, ts: list[float], xyz: list[float],
                                                          fdp: str, name: str) -> None:
    from facecore.teach import TeachKey, TeachSpec, load_teach, save_teach

    spec = TeachSpec([TeachKey(t, {fdp: np.array(xyz)}) for t in ts], "position", None, name, "", "<teach>")
    out = tmp_path / "t.teach.yaml"
    try:
        save_teach(spec, out)
    except MienError as e:
        assert "would not read back" in str(e) and "\n" not in str(e) and not out.exists()
        return
    back = load_teach(out)
    assert [k.t for k in back.keys] == ts and np.array_equal(back.keys[0].points[fdp], xyz)
    out.unlink()


_PLAIN = st.one_of(st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=False, allow_infinity=False).map(repr),
                   st.sampled_from(["0", "-0", "+3", "1.", "1e5", "1.e5", "5E-3", "00.5"]))
_ODD = st.sampled_from([".5", "-.5", "01", "-007", "99999999999999999999", "1_0", "1:30", "", "1 2", "0b1",
                        "1e400", "1e", "--1", "1-2", ".", "1.2.3"])


@settings(max_examples=80, deadline=None)
@given(tokens=st.lists(_PLAIN, min_size=60, max_size=400), odd=st.one_of(st.none(), _ODD),
       at=st.integers(0, 400), trailing=st.booleans(), key=st.sampled_from(["a", "  jaw_open", "- v", '  "2.10"']))
def test_the_fast_number_list_path_reads_what_the_yaml_parser_reads(tokens: list[str], odd: str | None, at: int,
                                                                   trailing: bool, key: str) -> None:
    """Issue 19's fast path for long number lists gives the same values, types and errors as PyYAML, with
    or without one item the fast path must leave to the parser."""
    import yaml

    from facecore import yamlio

    if odd is not None:
        tokens = [*tokens[:at], odd, *tokens[at:]]
    body = ", ".join(tokens) + (", " if trailing else "")
    text = f"{key}: [{body}]\n" + "# padding\n" * 500

    def read(fast: bool) -> object:
        try:
            return yamlio.load_yaml_text(text) if fast else yaml.load(text, Loader=yamlio._Loader)
        except (FileFormatError, yaml.YAMLError):
            return "error"

    def items(doc: object) -> list[object]:
        d = doc[0] if isinstance(doc, list) else doc
        assert isinstance(d, dict)
        return list(next(iter(d.values())))

    fast, slow = read(True), read(False)
    assert fast == slow
    if fast != "error":
        assert [type(x) for x in items(fast)] == [type(x) for x in items(slow)]
