"""Bad input on the command line: every command answers with exit code 2 and ONE line on stderr that names
the file (or the option) and the reason; never a traceback, never a lost file.

The inputs are made once per module in a scratch folder (``files``): broken YAML, wrong kinds of file,
NaN, huge numbers, folders given as files, truncated FAP files, broken meshes, landmarks off the mesh. A
case is ``(command line, text the one line must contain)``; ``{d}`` is the scratch folder. Faces are the
small synthetic test face saved to a file, so no case builds the built-in head or renders a picture.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import facecore as fc
from app.cli import main
from facecore.errors import OutputError
from facecore.face import save_face
from facecore.template import REQUIRED

PRESETS = Path(__file__).resolve().parents[1] / "presets"
HAPPY = (PRESETS / "happy.yaml").read_text()


def _unit(channels: str, times: str = "[0, 1]") -> str:
    return f"schema: mien/unit@1\nname: x\ntimes: {times}\nchannels:\n{channels}"


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The scratch folder with every good and bad input the cases name."""
    d = tmp_path_factory.mktemp("robust")

    def w(name: str, data: str | bytes) -> None:
        (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())

    rng = np.random.default_rng(7)
    junk = bytes(rng.integers(0, 256, 3000, dtype=np.uint8))
    # Units.
    w("happy.yaml", HAPPY)
    w("malformed.yaml", "schema: mien/unit@1\nname: [unclosed\ntimes: [0, 1\n")
    w("unknown_ctl.yaml", _unit("  zygomatic_majr_l: [0, 0.2]\n"))
    w("empty.yaml", "")
    w("random.yaml", b"\x8b" + junk)
    w("nan.yaml", _unit("  jaw_open: [0, .nan]\n"))
    w("huge.yaml", _unit("  jaw_open: [0, 1e400]\n"))
    w("hugeint.yaml", _unit("  jaw_open: [0, " + "9" * 400 + "]\n"))
    w("dupkey.yaml", _unit("  jaw_open: [0, 1]\n  jaw_open: [0, 0.5]\n"))
    w("nul.yaml", b"schema: mien/unit@1\x00\n")
    w("latin1.yaml", "schema: mien/unit@1\nname: caf\xe9\ntimes: [0]\nchannels: {}\n".encode("latin-1"))
    w("long.yaml", _unit("  jaw_open: [0, 1]\n", "[0, 100000000]"))
    w("nonincr.yaml", _unit("  jaw_open: [0, 1, 0]\n", "[0, 1, 1]"))
    w("noschema.yaml", "name: x\ntimes: [0]\nchannels: {}\n")
    w("nlkey.yaml", _unit('  "jaw\\nopen": [0, 1]\n'))
    (d / "adir.yaml").mkdir()
    (d / "dir.fap").mkdir()
    w("afile.txt", "not a folder\n")
    # A face file (the synthetic face: small and quick) and files of other kinds.
    face = fc.synthetic_face()
    save_face(face, d / "face.yaml")
    import trimesh

    trimesh.Trimesh(np.asarray(face.rest), face.faces, process=False).export(d / "mesh.obj")
    w("empty.obj", "")
    w("garbage.obj", junk)
    w("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    w("mesh.xyz", "1 2 3\n")
    obj = (d / "mesh.obj").read_text().splitlines()
    first = next(i for i, line in enumerate(obj) if line.startswith("v "))
    w("nan.obj", "\n".join([*obj[:first], "v nan 0 0", *obj[first + 1:]]) + "\n")
    # Landmarks for the mesh: every required point on some vertex (the geometry is not a head, but each
    # error below is found before the fit).
    pts = {k: i * 7 for i, k in enumerate(REQUIRED)}

    def lm(name: str, points: dict[str, object], **extra: object) -> None:
        w(name, yaml.safe_dump({"schema": "mien/landmarks@1", "points": points, **extra}))

    lm("lm_missing.yaml", {k: v for k, v in pts.items() if k not in ("2.1", "4.5", "9.15")})
    lm("lm_oob.yaml", {**pts, "2.1": 10**9})
    lm("lm_far.yaml", {**pts, "2.1": [5.0, 5.0, 5.0]})
    lm("lm_unknown.yaml", {**pts, "99.1": 3})
    lm("lm_field.yaml", pts, colour="red")
    lm("lm_units.yaml", pts, units="furlong")
    # Teach files on the synthetic face.
    ok_key = {"t": 0.0, "points": {"8.3": [float(x) for x in face.rest[face.landmarks["8.3"]]]}}

    def teach(name: str, keys: list[dict[str, object]], **extra: object) -> None:
        w(name, yaml.safe_dump({"schema": "mien/teach@1", "face": "face.yaml", "keyframes": keys, **extra}))

    teach("t_ok.yaml", [ok_key, {**ok_key, "t": 0.5}])
    teach("t_fdp.yaml", [{"t": 0.0, "points": {"12.1": [0, 0, 0]}}])
    teach("t_nonincr.yaml", [ok_key, ok_key])
    teach("t_huge.yaml", [{"t": 0.0, "points": {"8.3": [1e300, 0.0, 0.0]}}])
    teach("t_long.yaml", [ok_key, {**ok_key, "t": 1e7}])
    teach("t_noface.yaml", [ok_key], face="nowhere.yaml")
    teach("t_mode.yaml", [ok_key], mode="rotation")
    # FAP and CSV files.
    mask = " ".join(["0", "0", "1"] + ["0"] * 65)
    w("ok.fap", f"2.1 x 25 2\n{mask}\n0 100\n{mask}\n1 200\n")
    w("trunc.fap", f"2.1 x 25 3\n{mask}\n0 100\n{mask}\n")
    w("masklen.fap", f"2.1 x 25 1\n{mask} 1\n0 100\n")
    w("nonint.fap", f"2.1 x 25 1\n{mask}\nx 100\n")
    w("nanval.fap", f"2.1 x 25 1\n{mask}\n0 nan\n")
    w("slow.fap", f"2.1 x 0.000000001 2\n{mask}\n0 100\n{mask}\n1 200\n")
    w("empty.fap", "")
    w("random.fap", junk)
    w("ok.csv", "frame,time,jaw_open\n0,0,0\n1,0.5,0.4\n")
    w("badcol.csv", "frame,time,jaw_opn\n0,0,0\n")
    w("nan.csv", "frame,time,jaw_open\n0,0,nan\n")
    w("bigtime.csv", "frame,time,jaw_open\n0,0,0\n1,1e300,0.4\n")
    # Issue 19: files that read as numbers but break the maths, YAML 1.1 numbers, degenerate rigs.
    def profile(name: str, params: str) -> None:
        w(name, _unit("  jaw_open: [0, 0.5]\n").replace(
            "channels:", f"interpolation: muscle\nmuscle: {{{params}}}\nchannels:"))

    profile("tinysigma.yaml", "sigma1: 1.0e-300")
    profile("tinyeps.yaml", "epsilon: 5.0e-324")
    profile("widesigma.yaml", "sigma2: 1.0e+300")
    w("sexa.yaml", _unit("  jaw_open: [0, 0.5]\n", "[0, 1:30]"))
    w("underscore.yaml", _unit("  jaw_open: [0, 0_4]\n"))
    w("octal.yaml", _unit("  jaw_open: [0, 0.5]\n", "[0, 017]"))
    w("binary.yaml", _unit("  jaw_open: [0, 0.5]\n", "[0, 0b11]"))
    w("under.csv", "frame,time,jaw_open\n0,0,0\n1,0.5,0_4\n")
    w("sexa.csv", "frame,time,jaw_open\n0,0,0\n1,1:30,0.4\n")
    w("under.fap", f"2.1 x 25 1\n{mask}\n0 1_00\n")
    w("span.yaml", _unit("  jaw_open: [0, 0.5]\n", "[0, 1000000]"))
    from facecore.face import face_to_doc
    from facecore.yamlio import dump_yaml

    def bad_face(name: str, edit: object) -> None:
        doc = face_to_doc(face)
        edit(doc["rig"])  # type: ignore[operator]
        w(name, dump_yaml(doc))

    from test_fap import fap_face  # the synthetic face with the feature points FAP units need

    save_face(fap_face(), d / "face_fap.yaml")
    bad_face("f_jawaxis.yaml", lambda r: r["jaw"].update(axis=[0.0, 0.0, 0.0]))
    bad_face("f_thrust.yaml", lambda r: r["jaw"].update(thrust_axis=[1e-300, 0.0, 0.0]))
    bad_face("f_mouth.yaml", lambda r: r["jaw"].update(mouth_width=0.0))
    bad_face("f_headframe.yaml", lambda r: r["head"].update(frame=[[1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0]]))
    bad_face("f_mirrored.yaml", lambda r: r["head"].update(frame=[[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    bad_face("f_sphframe.yaml", lambda r: r["sphincters"]["orbicularis_oris"].update(frame=[[0.0] * 3] * 3))
    bad_face("f_pivot.yaml", lambda r: r["jaw"].update(pivot=[5000.0, 0.0, 0.0]))
    bad_face("f_eyeaxis.yaml", lambda r: r["eyes"]["l"].update(yaw_axis=[0.0, 0.0, 0.0]))
    # A mesh file far too large to read (sparse: no disk used), and outputs that are not regular files.
    with open(d / "huge.obj", "wb") as f:
        f.truncate(600 << 20)
    (d / "docsbad" / "yawn.gif").mkdir(parents=True)  # docs-images: the last picture's name is a folder
    (d / "docsbad" / "happy.png").write_bytes(b"old picture")
    if hasattr(os, "mkfifo"):
        os.mkfifo(d / "fifo.yaml")
        os.mkfifo(d / "fifo.csv")
    return d


_proc = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's read-only folder")

CASES: list[tuple[str, str]] = [
    # Reading units: every kind of bad file, for `info` (the others share the reader).
    ("info {d}/malformed.yaml", "malformed.yaml: line 3"),
    ("info {d}/unknown_ctl.yaml", "did you mean 'zygomatic_major_l'"),
    ("info {d}/empty.yaml", "empty.yaml: the file is empty"),
    ("info {d}/random.yaml", "random.yaml: byte 0: not UTF-8"),
    ("info {d}/nan.yaml", "nan.yaml: channels.jaw_open[1]"),
    ("info {d}/huge.yaml", "huge.yaml: channels.jaw_open[1]: inf"),
    ("info {d}/hugeint.yaml", "hugeint.yaml: line 5"),
    ("info {d}/dupkey.yaml", "'jaw_open' is given twice"),
    ("info {d}/nul.yaml", "nul.yaml: line 1: contains a NUL byte"),
    ("info {d}/latin1.yaml", "latin1.yaml: byte"),
    ("info {d}/long.yaml", "long.yaml: times[1]"),
    ("info {d}/nonincr.yaml", "nonincr.yaml: times[2]"),
    ("info {d}/noschema.yaml", "noschema.yaml: schema: missing"),
    ("info {d}/nlkey.yaml", "nlkey.yaml: channels.jaw\\nopen: unknown control"),
    ("info {d}/adir.yaml", "adir.yaml: is a folder"),
    ("info {d}/missing.yaml", "missing.yaml: no such file"),
    ("info {d}/ok.fap", "ok.fap: this is an MPEG-4 FAP file"),
    ("info {d}/mesh.obj", "mesh.obj: this is a mesh file"),
    # compose
    ("compose add {d}/happy.yaml {d}/face.yaml -o {d}/o.yaml", "face.yaml: schema: this is a mien/face file"),
    ("compose mul -1 {d}/happy.yaml -o {d}/o.yaml", "factor must be > 0"),
    ("compose mul nan {d}/happy.yaml -o {d}/o.yaml", "factor must be a real number"),
    ("compose", "give an operation"),
    ("compose add happy yawn -o {d}/o.yaml", "'happy' has 3 keys"),
    ("compose add happy yawn --resample --fps 1e9 -o {d}/o.yaml", "--fps"),
    ("compose seq happy sad --transition 1e308 -o {d}/o.yaml", "transition"),
    ("compose add happy happy -o {d}/adir.yaml", "adir.yaml: is a folder"),
    ("compose add happy happy -o {d}/nofolder/o.yaml", "folder '{d}/nofolder' does not exist"),
    ("compose add happy happy -o {d}/afile.txt/o.yaml", "afile.txt' is not a folder"),
    pytest.param("compose add happy happy -o /proc/o.yaml", "/proc/o.yaml: cannot create files", marks=_proc),
    ("compose add happy happy -o ''", "the output path is empty"),
    # segment
    ("segment happy -o {d}/afile.txt", "afile.txt: exists and is not a folder"),
    ("segment happy -o {d}/seg --fps 0", "fps must be a positive number"),
    ("segment happy -o {d}/seg --fps 1e9", "argument --fps: '1e9'"),
    # au
    ("au '' -o {d}/o.yaml", "FACS code"),
    ("au 99 -o {d}/o.yaml", "AU99 is not mapped"),
    ("au 1+ -o {d}/o.yaml", "'1+'"),
    ("au 12Z -o {d}/o.yaml", "'12Z'"),
    ("au '1\n2' -o {d}/o.yaml", "FACS code '1\\n2'"),
    ("au L12+R -o {d}/o.yaml", "'R' is not an action unit"),
    ("au 12 --ramp 1e308 -o {d}/o.yaml", "--ramp"),
    ("au 12 -o {d}/adir.yaml", "adir.yaml: is a folder"),
    ("au 12 -o {d}/o.yaml --name ' '", "--name ' ': expected a name that is not blank"),
    ("compose mul 0.5 happy -o {d}/o.yaml --name ''", "--name ''"),
    ("import {d}/ok.csv -o {d}/i.yaml --name ' '", "--name ' '"),
    # render and sheet: all refused before any OpenGL
    ("render happy -o {d}/r.png --size 0x0", "--size '0x0'"),
    ("render happy -o {d}/r.png --size 99999x99999", "--size '99999x99999'"),
    ("render happy -o {d}/r.png --size abc", "--size 'abc'"),
    ("render happy -o {d}/r.gif --fps 0", "--fps"),
    ("render happy -o {d}/r.png --time nan", "--time"),
    ("render happy -o {d}/r.jpg", "r.jpg: unknown output type '.jpg'"),
    ("render happy -o {d}/nofolder/r.png", "nofolder' does not exist"),
    pytest.param("render happy -o /proc/r.mp4", "/proc/r.mp4", marks=_proc),
    ("render happy -o {d}/r.png --face {d}/random.yaml", "random.yaml: byte 0"),
    ("render yawn -o {d}/r.gif --size 8192x8192 --fps 120", "r.gif: 301 frames of 8192x8192 need 56.4 GiB"),
    ("render happy -o {d}/r.png --face {d}/mesh.obj", "mesh.obj: this is a mesh file"),
    ("render happy -o {d}/r.png --face {d}/adir.yaml", "adir.yaml: is a folder"),
    ("render {d}/face.yaml -o {d}/r.png", "face.yaml: schema: this is a mien/face file, expected mien/unit"),
    ("sheet happy sad -o {d}/s.jpg", "s.jpg"),
    ("sheet happy sad -o {d}/s.png --columns 0", "--columns"),
    ("sheet happy {d}/nan.yaml -o {d}/s.png", "nan.yaml: channels.jaw_open[1]"),
    # export
    ("export happy -o {d}/e.xyz", "e.xyz: unknown export type"),
    ("export happy -o {d}/nofolder/e.csv", "nofolder' does not exist"),
    ("export happy -o {d}/e.csv --fps 0", "--fps"),
    ("export happy -o {d}/e.fap --face {d}/face.yaml", "face.yaml: face 'synthetic' lacks feature point"),
    ("export {d}/long.yaml -o {d}/e.csv", "long.yaml: times[1]"),
    # import
    ("import {d}/trunc.fap -o {d}/i.yaml", "trunc.fap: line 4: file ends after 1 of 3 frames"),
    ("import {d}/masklen.fap -o {d}/i.yaml", "masklen.fap: line 2: mask of frame 0 has 69 flags"),
    ("import {d}/nonint.fap -o {d}/i.yaml", "nonint.fap: line 3"),
    ("import {d}/nanval.fap -o {d}/i.yaml", "nanval.fap: line 3"),
    ("import {d}/slow.fap -o {d}/i.yaml", "slow.fap: line 1"),
    ("import {d}/empty.fap -o {d}/i.yaml", "empty.fap: line 1"),
    ("import {d}/random.fap -o {d}/i.yaml", "random.fap: byte"),
    ("import {d}/dir.fap -o {d}/i.yaml", "dir.fap: is a folder"),
    ("import {d}/happy.yaml -o {d}/i.yaml", "happy.yaml: unknown import type '.yaml'"),
    ("import {d}/badcol.csv -o {d}/i.yaml", "badcol.csv: line 1, column 3: unknown control 'jaw_opn'"),
    ("import {d}/nan.csv -o {d}/i.yaml", "nan.csv: line 2"),
    ("import {d}/bigtime.csv -o {d}/i.yaml", "bigtime.csv: line 3"),
    ("import {d}/ok.csv -o {d}/adir.yaml", "adir.yaml: is a folder"),
    ("import {d}/ok.fap -o {d}/i.yaml --face {d}/face.yaml", "face.yaml: face 'synthetic' lacks"),
    # teach
    ("teach {d}/t_fdp.yaml -o {d}/u.yaml", "t_fdp.yaml: keyframes[0].points.12.1: not an MPEG-4 feature point"),
    ("teach {d}/t_nonincr.yaml -o {d}/u.yaml", "t_nonincr.yaml: keyframes[1].t: times must increase"),
    ("teach {d}/t_huge.yaml -o {d}/u.yaml", "t_huge.yaml: keyframes[0].points.8.3"),
    ("teach {d}/t_long.yaml -o {d}/u.yaml", "t_long.yaml: keyframes[1].t"),
    ("teach {d}/t_noface.yaml -o {d}/u.yaml", "t_noface.yaml: face: "),
    ("teach {d}/t_mode.yaml -o {d}/u.yaml", "t_mode.yaml: mode"),
    ("teach {d}/t_ok.yaml -o {d}/u.yaml --fps 1e9", "fps"),
    ("teach {d}/happy.yaml -o {d}/u.yaml", "happy.yaml: schema: this is a mien/unit file, expected mien/teach"),
    ("teach {d}/missing.yaml -o {d}/u.yaml", "missing.yaml: no such file"),
    ("teach {d}/t_ok.yaml -o {d}/adir.yaml", "adir.yaml: is a folder"),
    # rig
    ("rig {d}/empty.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "empty.obj: the file is empty"),
    ("rig {d}/garbage.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "garbage.obj: line 1: not UTF-8 text"),
    ("rig {d}/points.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "points.obj: no faces"),
    ("rig {d}/nan.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "nan.obj: line 2: v: not all finite"),
    ("rig {d}/mesh.xyz -l {d}/lm_missing.yaml -o {d}/f.yaml", "mesh.xyz: .xyz: not a mesh format"),
    ("rig {d}/adir.yaml -l {d}/lm_missing.yaml -o {d}/f.yaml", "adir.yaml: is a folder"),
    ("rig {d}/happy.yaml -l {d}/lm_missing.yaml -o {d}/f.yaml", "happy.yaml: .yaml: not a mesh format"),
    ("rig {d}/mesh.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "lm_missing.yaml: missing feature points 2.1, 4.5, 9.15"),
    ("rig {d}/mesh.obj -l {d}/lm_oob.yaml -o {d}/f.yaml", "lm_oob.yaml: points.2.1: vertex 1000000000"),
    ("rig {d}/mesh.obj -l {d}/lm_far.yaml -o {d}/f.yaml", "lm_far.yaml: points.2.1: [5, 5, 5]"),
    ("rig {d}/mesh.obj -l {d}/lm_unknown.yaml -o {d}/f.yaml", "lm_unknown.yaml: points.99.1"),
    ("rig {d}/mesh.obj -l {d}/lm_field.yaml -o {d}/f.yaml", "lm_field.yaml: colour: unknown field"),
    ("rig {d}/mesh.obj -l {d}/lm_units.yaml -o {d}/f.yaml", "lm_units.yaml: units"),
    ("rig {d}/mesh.obj -l {d}/face.yaml -o {d}/f.yaml", "face.yaml: schema: this is a mien/face file"),
    ("rig {d}/mesh.obj -l {d}/lm_missing.yaml -o {d}/adir.yaml", "adir.yaml: is a folder"),
    # bench and docs-images: refused before minutes of work
    ("bench --only nosuch", "--only 'nosuch' matches no benchmark group"),
    ("bench --only deform_cpu --json {d}/adir.yaml", "adir.yaml: is a folder"),
    ("docs-images {d}/afile.txt", "afile.txt: exists and is not a folder"),
    ("docs-images {d}/docs --gif-size abc", "--gif-size 'abc'"),
    ("docs-images {d}/docs --fps 0", "--fps"),
    # Issue 19, validate equals use: what the maths cannot take is refused by the reader (validate, info
    # and every command alike), naming the field.
    ("validate {d}/tinysigma.yaml", "tinysigma.yaml: muscle: sigma1 must be in [0.01, 10]"),
    ("export {d}/tinysigma.yaml -o {d}/e.csv", "tinysigma.yaml: muscle: sigma1"),
    ("segment {d}/tinyeps.yaml -o {d}/seg", "tinyeps.yaml: muscle: epsilon must be in [0.01, 0.99]"),
    ("compose mul 0.5 {d}/tinyeps.yaml -o {d}/o.yaml", "tinyeps.yaml: muscle: epsilon"),
    ("info {d}/widesigma.yaml", "widesigma.yaml: muscle: sigma2"),
    ("validate {d}/f_jawaxis.yaml", "f_jawaxis.yaml: jaw.axis: [0, 0, 0] is not a direction"),
    ("render happy -o {d}/r.png --face {d}/f_jawaxis.yaml", "f_jawaxis.yaml: jaw.axis"),
    ("export happy -o {d}/e.glb --face {d}/f_thrust.yaml", "f_thrust.yaml: jaw.thrust_axis"),
    ("validate {d}/f_mouth.yaml", "f_mouth.yaml: jaw.mouth_width"),
    ("validate {d}/f_headframe.yaml", "f_headframe.yaml: head.frame: not a frame"),
    ("info {d}/f_mirrored.yaml", "f_mirrored.yaml: head.frame: not a frame"),
    ("validate {d}/f_sphframe.yaml", "f_sphframe.yaml: sphincters.orbicularis_oris.frame"),
    ("validate {d}/f_pivot.yaml", "f_pivot.yaml: jaw.pivot: a coordinate beyond 1000 m"),
    ("export happy -o {d}/e.fap --face {d}/f_eyeaxis.yaml", "f_eyeaxis.yaml: eyes.l.yaw_axis"),
    # YAML 1.2 numbers only, in YAML, CSV and FAP files.
    ("info {d}/sexa.yaml", "sexa.yaml: line 3, column 12: '1:30' is a YAML 1.1 base-60"),
    ("info {d}/underscore.yaml", "underscore.yaml: line 5, column 17: '0_4' is an underscored number"),
    ("validate {d}/octal.yaml", "octal.yaml: line 3, column 12: '017' has a leading zero"),
    ("info {d}/binary.yaml", "'0b11' is a YAML 1.1 binary number"),
    ("import {d}/under.csv -o {d}/i.yaml", "under.csv: line 3, column 3 (jaw_open): '0_4' is an underscored"),
    ("import {d}/sexa.csv -o {d}/i.yaml", "sexa.csv: line 3, column 2 (time): '1:30' is not a finite number"),
    ("import {d}/under.fap -o {d}/i.yaml", "under.fap: line 3: FAP 3 (open_jaw) value '1_00' is an underscored"),
    # Option values: checked when the command line is read, the option named.
    ("render happy -o {d}/r.gif --fps 0.0001", "argument --fps: '0.0001'"),
    ("render happy -o {d}/r.mp4 --fps 1e-300", "argument --fps"),
    ("render happy -o {d}/r.png --time 1e308", "argument --time: '1e308'"),
    ("au 12 --hold 1e-320 -o {d}/o.yaml", "argument --hold: '1e-320': expected 0 or seconds from 0.001"),
    ("au 12 --ramp 0 -o {d}/o.yaml", "argument --ramp: '0'"),
    ("au 12 --ramp -inf -o {d}/o.yaml", "argument --ramp"),
    ("compose seq happy sad --transition 1e-300 -o {d}/o.yaml", "argument --transition: '1e-300'"),
    ("compose seq happy sad --transition -1 -o {d}/o.yaml", "argument --transition"),
    ("compose add happy happy --resample --fps 0 -o {d}/o.yaml", "argument --fps: '0'"),
    ("segment happy -o {d}/seg --threshold 0", "argument --threshold: '0'"),
    ("segment happy -o {d}/seg --min-rest nan", "argument --min-rest: 'nan' is not a finite number"),
    ("export happy -o {d}/e.glb --tol nan", "argument --tol"),
    ("export happy -o {d}/e.csv --fps inf", "argument --fps: 'inf' is not a finite number"),
    ("teach {d}/t_ok.yaml -o {d}/u.yaml --fps -3", "argument --fps"),
    ("sheet happy -o {d}/s.png --columns 1e3", "argument --columns: '1e3' is not a whole number"),
    ("studio --frames 0", "argument --frames: '0'"),
    ("docs-images {d}/docs --fps 1e-9", "argument --fps"),
    # A unit that spans a million seconds: the line names the unit.
    ("render {d}/span.yaml -o {d}/r.gif --face {d}/face.yaml", "span.yaml: 1e+06 s at 25 fps"),
    ("export {d}/span.yaml -o {d}/e.csv", "span.yaml: 1e+06 s at 30 fps"),
    ("segment {d}/span.yaml -o {d}/seg", "span.yaml: 1e+06 s"),
    # File names the OS cannot take: one line, input or output.
    ("info {d}/" + "n" * 300 + ".yaml", "a file name of 305 bytes (at most 255"),
    ("compose mul 0.5 happy -o {d}/" + "n" * 300 + ".yaml", "a file name of 305 bytes"),
    ("render happy -o {d}/" + "n" * 300 + ".png", "a file name of 304 bytes"),
    ("segment happy -o {d}/" + "n" * 300, "a file name of 300 bytes"),
    ("render happy -o {d}/r.png --face " + "f" * 300 + ".yaml", "a file name of 305 bytes"),
    ("rig {d}/" + "m" * 300 + ".obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "a file name of 304 bytes"),
    ("validate " + "/".join(["d" * 200] * 25), "the path is 5024 bytes long"),
    # Sizes before work.
    ("rig {d}/huge.obj -l {d}/lm_missing.yaml -o {d}/f.yaml", "huge.obj: is 600 MiB; a mesh Mien reads is at most 512"),
    ("sheet happy sad yawn happy sad yawn happy sad yawn -o {d}/s.png --size 8192x8192",
     "s.png: a sheet of 9 cells of 8192x8192 is 25392x28122 pixels"),
    # Multi-file outputs check every target first (and docs-images renders nothing before that).
    ("docs-images {d}/docsbad", "docsbad/yawn.gif: is a folder; give a file name"),
    # Outputs that exist and are not regular files are never replaced.
    pytest.param("compose mul 0.5 happy -o {d}/fifo.yaml", "fifo.yaml: exists and is not a regular file",
                 marks=_proc),
    pytest.param("export happy -o {d}/fifo.csv", "fifo.csv: exists and is not a regular file", marks=_proc),
    pytest.param("compose mul 0.5 happy -o /dev/full", "/dev/full: exists and is not a regular file", marks=_proc),
    pytest.param("render happy -o /dev/null", "/dev/null", marks=_proc),
    pytest.param("info {d}/fifo.yaml", "fifo.yaml: is not a regular file", marks=_proc),
]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse
        rc = int(e.code or 0)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize(("line", "expect"), CASES)
def test_bad_input_is_one_line_exit_2(files: Path, capsys: pytest.CaptureFixture[str], line: str,
                                      expect: str) -> None:
    argv = [a.replace("{d}", str(files)) for a in shlex.split(line)]
    rc, _, err = _run(argv, capsys)
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith("mien"), err
    assert expect.replace("{d}", str(files)) in lines[0], err


def test_validate_reports_each_bad_file_once(files: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = [files / "happy.yaml", files / "face.yaml", files / "t_ok.yaml", files / "ok.fap", files / "ok.csv"]
    bad = [files / n for n in ("random.yaml", "nan.yaml", "empty.yaml", "missing.yaml", "adir.yaml",
                               "dupkey.yaml", "lm_missing.yaml", "lm_field.yaml", "t_fdp.yaml", "trunc.fap",
                               "badcol.csv", "mesh.obj")]
    rc, out, err = _run(["validate", *map(str, good + bad)], capsys)
    assert rc == 2 and "Traceback" not in err
    err_lines = err.strip().splitlines()
    assert len(err_lines) == len(bad), err
    for p, line in zip(bad, err_lines, strict=True):
        assert str(p) in line, (p, line)
    out_lines = out.strip().splitlines()
    assert [line.split(": ok")[0] for line in out_lines] == [str(p) for p in good], out
    rc, out, err = _run(["validate", "-q", *map(str, good)], capsys)
    assert rc == 0 and out == "" and err == ""


def test_a_failed_command_leaves_the_old_output_alone(files: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = files / "keep.yaml"
    out.write_text(HAPPY)
    os.chmod(out, 0o640)
    for line in (f"compose add {files}/happy.yaml {files}/nan.yaml -o {out}",
                 f"compose mul nan happy -o {out}", f"import {files}/trunc.fap -o {out}",
                 f"teach {files}/t_fdp.yaml -o {out}"):
        rc, _, err = _run(shlex.split(line), capsys)
        assert rc == 2 and err.count("\n") == 1, err
        assert out.read_text() == HAPPY
    # A good run replaces it, keeping its permissions (an atomic save must not leave mkstemp's 0600).
    rc, _, err = _run(["compose", "mul", "0.5", str(files / "happy.yaml"), "-o", str(out)], capsys)
    assert rc == 0, err
    assert out.read_text() != HAPPY and fc.load_unit(out).n_keys == 3
    assert os.stat(out).st_mode & 0o777 == 0o640
    assert sorted(p.name for p in files.iterdir() if p.name.startswith(".keep.yaml")) == []


def test_good_inputs_still_work(files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The checks above do not refuse the ordinary: a unit round trip through compose, CSV and segment, a
    warning (not an error) for a value out of range, and --time past the end of a unit."""
    o = tmp_path
    for line in (f"compose add happy vowel_o -o {o}/a.yaml", f"compose mul 0.5 {o}/a.yaml -o {o}/m.yaml",
                 f"au 1+2+5B+26 -o {o}/au.yaml", f"export {o}/m.yaml -o {o}/m.csv",
                 f"import {o}/m.csv -o {o}/back.yaml", f"segment {o}/back.yaml -o {o}/segs",
                 f"info {o}/back.yaml", f"import {files}/ok.fap -o {o}/fap.yaml",
                 f"validate {o}/a.yaml {o}/fap.yaml {files}/face.yaml"):
        rc, _, err = _run(shlex.split(line), capsys)
        assert rc == 0 and err == "", (line, err)
    (o / "loud.yaml").write_text(_unit("  jaw_open: [0, 5]\n"))
    rc, _, err = _run(["info", str(o / "loud.yaml")], capsys)
    assert rc == 0 and err.count("\n") == 1 and "clamped" in err
    # YAML 1.2 numbers and FDP ids that look like floats read as written.
    (o / "yaml12.yaml").write_text(_unit("  jaw_open: [0, 5e-1]\n"))
    assert fc.load_unit(o / "yaml12.yaml").values[1, fc.INDEX["jaw_open"]] == 0.5


@pytest.mark.gl
def test_render_time_outside_the_unit_warns(files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(["render", "happy", "-o", str(tmp_path / "r.png"), "--size", "16x16", "--time", "99",
                         "--face", str(files / "face.yaml")], capsys)
    assert rc == 0, err
    assert err.count("\n") == 1 and "outside the unit" in err and (tmp_path / "r.png").stat().st_size > 0


# --- issue 19: transactional outputs ------------------------------------------------------------------

def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_segment_checks_every_target_before_writing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A later output name taken by a folder: one line, and the earlier files are not replaced."""
    out = tmp_path / "seg"
    rc, _, err = _run(["segment", "yawn", "-o", str(out)], capsys)
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert len(names) >= 2
    (out / names[0]).write_text("old\n")
    (out / names[-1]).unlink()
    (out / names[-1]).mkdir()
    before = _snapshot(out)
    rc, _, err = _run(["segment", "yawn", "-o", str(out)], capsys)
    assert rc == 2 and err.count("\n") == 1 and f"{names[-1]}: is a folder" in err, err
    assert _snapshot(out) == before
    assert sorted(p.name for p in out.iterdir()) == names  # no temporary folder left behind


def test_segment_failing_midway_leaves_the_folder_as_it_was(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk on the second file (simulated): nothing replaced, nothing new, no temporary files."""
    import errno

    import facecore.units as units_mod

    out = tmp_path / "seg"
    out.mkdir()
    rc, _, err = _run(["segment", "yawn", "-o", str(out)], capsys)
    assert rc == 0, err
    for p in out.iterdir():
        p.write_text("old\n")
    (out / "other.txt").write_text("mine\n")
    before = _snapshot(out)
    real = units_mod.atomic_write_text
    calls = []

    def full(path: object, text: str) -> None:
        calls.append(path)
        if len(calls) == 2:
            raise OutputError(path, f"cannot write ({os.strerror(errno.ENOSPC)})")
        real(path, text)  # type: ignore[arg-type]

    monkeypatch.setattr(units_mod, "atomic_write_text", full)
    rc, _, err = _run(["segment", "yawn", "-o", str(out)], capsys)
    assert rc == 2 and err.count("\n") == 1 and "No space left" in err, err
    assert _snapshot(out) == before
    assert sorted(p.name for p in out.iterdir()) == sorted(before)


def test_output_set_moves_all_or_nothing(tmp_path: Path) -> None:
    from facecore.yamlio import OutputSet, atomic_write_text

    out = tmp_path / "new" / "deeper"
    with pytest.raises(RuntimeError), OutputSet(out, ["a.txt", "b.txt"]) as files:
        atomic_write_text(files.path("a.txt"), "a")
        raise RuntimeError("boom")
    assert not (tmp_path / "new").exists()  # folders it made are gone again
    with OutputSet(out, ["a.txt", "b.txt"]) as files:
        atomic_write_text(files.path("a.txt"), "a")
        atomic_write_text(files.path("b.txt"), "b")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt"]
    with pytest.raises(OutputError, match="written twice"):
        OutputSet(out, ["a.txt", "a.txt"])


# --- issue 19: round trips and a face mien rig must not write -------------------------------------------

def test_rig_refuses_a_stray_vertex_before_writing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """One vertex 5 km away (in a mesh in millimetres): the face reader would refuse the face, so mien rig
    refuses the mesh, in one line naming the vertex, before the fit and without numpy warnings."""
    import warnings

    import trimesh

    from facecore.head.generate import build_skin

    head = fc.default_face()
    skin, f, _ = build_skin(4.0)
    pts = {k: [float(c) for c in head.rest[v] * 1000.0] for k, v in head.landmarks.items()}
    (tmp_path / "lm.yaml").write_text(yaml.safe_dump({"schema": "mien/landmarks@1", "units": "mm", "points": pts}))
    for far, expect in ((5e6, "lies 5e+03 m from the face"), (1e300, "a coordinate of 1e+300")):
        verts = np.vstack([skin * 1000.0, [[far, 0.0, 0.0]]])
        trimesh.Trimesh(verts, f, process=False).export(tmp_path / "stray.obj")
        out = tmp_path / "f.yaml"
        out.write_text("keep\n")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            rc, _, err = _run(["rig", str(tmp_path / "stray.obj"), "-l", str(tmp_path / "lm.yaml"), "-o", str(out)],
                              capsys)
        assert rc == 2 and err.count("\n") == 1, err
        assert f"stray.obj: vertex {len(skin)}: " in err and expect in err, err
        assert out.read_text() == "keep\n"


_CONTROL = st.sampled_from(list(fc.NAMES))


@st.composite
def _units(draw: st.DrawFn) -> fc.Unit:
    """Random valid units: 1-6 keys, either interpolation, any valid profile, a few controls in range."""
    n = draw(st.integers(1, 6))
    steps = draw(st.lists(st.floats(1e-3, 5.0), min_size=n - 1, max_size=n - 1))
    start = draw(st.floats(-100.0, 100.0))
    times = np.concatenate([[start], start + np.cumsum(steps)]) if steps else np.array([start])
    values = np.zeros((n, len(fc.NAMES)))
    for name in draw(st.sets(_CONTROL, max_size=5)):
        j = fc.INDEX[name]
        values[:, j] = draw(st.lists(st.floats(float(fc.LO[j]), float(fc.HI[j])), min_size=n, max_size=n))
    modes = draw(st.lists(st.sampled_from(["linear", "muscle"]), min_size=n - 1, max_size=n - 1))
    from facecore.motion import EPSILON_RANGE, SIGMA_RANGE

    prof = fc.MuscleProfile(draw(st.floats(*EPSILON_RANGE)), draw(st.floats(*SIGMA_RANGE)),
                            draw(st.floats(*SIGMA_RANGE)))
    name = draw(st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12)
                .filter(lambda s: s.strip() != "" and s.isprintable()))  # a unit name is printable text
    return fc.Unit(times, values, modes, prof, name=name, description=draw(st.text(max_size=20)))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(unit=_units())
def test_random_valid_units_round_trip_and_every_command_takes_them(
        unit: fc.Unit, tmp_path_factory: pytest.TempPathFactory, files: Path) -> None:
    """Write a random valid unit; the reader takes back exactly what was written, and validate, info,
    compose, segment, export (CSV, FAP) and import work on it: what validates can be used."""
    import contextlib
    import io

    d = tmp_path_factory.mktemp("prop")
    path = d / "u.yaml"
    fc.save_unit(unit, path)
    back = fc.load_unit(path)
    assert np.array_equal(back.times, unit.times) and np.array_equal(back.values, unit.values)
    assert back.interpolation == unit.interpolation and back.name == unit.name
    assert back.profile == unit.profile or "muscle" not in unit.interpolation
    for argv in (["validate", str(path)], ["info", str(path)],
                 ["compose", "mul", "0.5", str(path), "-o", f"{d}/m.yaml"],
                 ["compose", "seq", str(path), str(path), "-o", f"{d}/s.yaml"],
                 ["compose", "add", str(path), str(path), "--resample", "-o", f"{d}/a.yaml"],
                 ["segment", str(path), "-o", f"{d}/seg"], ["export", str(path), "-o", f"{d}/e.csv"],
                 ["import", f"{d}/e.csv", "-o", f"{d}/i.yaml"],
                 ["export", str(path), "-o", f"{d}/e.fap", "--face", str(files / "face_fap.yaml")]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(argv)
        assert rc == 0, (argv, err.getvalue())
        assert "Traceback" not in err.getvalue()
    for out in ("m.yaml", "s.yaml", "a.yaml", "i.yaml"):
        fc.load_unit(d / out)  # everything written reads back


def test_a_long_unit_loads_exactly_through_the_fast_number_path(tmp_path: Path) -> None:
    """Issue 19: a million keys used to take 23-41 s and 1.5 GB. Long number lists now bypass PyYAML's
    per-node construction; here 200k keys load with the same values as the text says. How long a million
    takes is a `mien bench` row (io), not an assertion: no stopwatch in tests."""
    n = 200_000
    rng = np.random.default_rng(3)
    t = np.arange(n) / 30.0
    text = ("schema: mien/unit@1\nname: big\ntimes: [" + ", ".join(f"{x:.6f}" for x in t) + "]\nchannels:\n"
            + "".join(f"  {c}: [" + ", ".join(f"{x:.4f}" for x in rng.random(n) * 0.25) + "]\n"
                      for c in ("jaw_open", "zygomatic_major_l")))
    (tmp_path / "big.yaml").write_text(text)
    unit = fc.load_unit(tmp_path / "big.yaml")
    jaw = [float(v) for v in text.split("jaw_open: [")[1].split("]")[0].split(", ")]
    assert unit.n_keys == n
    np.testing.assert_array_equal(unit.values[:, fc.INDEX["jaw_open"]], jaw)
    np.testing.assert_array_equal(unit.times, [float(v) for v in text.split("times: [")[1].split("]")[0].split(", ")])


def test_studio_document_with_a_far_key_or_a_bad_profile_is_one_line_before_any_window(tmp_path: Path) -> None:
    """Issue 19: a key at 1e308 s hung the studio; a tiny-sigma profile gave three lines about a window."""
    far = tmp_path / "far.mien"
    far.write_text("schema: mien/studio@1\nname: far\nkeys:\n  jaw_open: [[0, 0], [1e308, 0.5]]\n")
    bad = tmp_path / "bad.mien"
    bad.write_text("schema: mien/studio@1\nname: bad\nprofile: {epsilon: 0.5, sigma1: 1e-300, sigma2: 1.0}\n")
    clip = tmp_path / "clip.mien"
    clip.write_text("schema: mien/studio@1\nname: c\nclips:\n- {start: 1e307, intensity: 1, track: 0, unit: "
                    "{schema: mien/unit@1, name: u, times: [0, 1], channels: {jaw_open: [0, 0.2]}}}\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for path, field in ((far, "keys.jaw_open[1].t"), (bad, "profile"), (clip, "clips[0]")):
        res = subprocess.run([sys.executable, "-m", "app", "studio", str(path)], capture_output=True, text=True,
                             env=env, timeout=120)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and str(path) in lines[0] and field in lines[0], res.stderr


# --- issue 19: a bounded fuzz run over the command line ------------------------------------------------

_FUZZ_COMMANDS = [
    ["info"], ["validate"], ["compose", "add"], ["compose", "mul"], ["compose", "seq"], ["segment"], ["au"],
    ["import"], ["export"], ["teach"], ["rig"],
]
_FUZZ_FILES = ["happy", "yawn", "happy.yaml", "nan.yaml", "tinysigma.yaml", "sexa.yaml", "underscore.yaml",
               "span.yaml", "random.yaml", "empty.yaml", "face.yaml", "f_jawaxis.yaml", "f_headframe.yaml",
               "ok.fap", "trunc.fap", "under.fap", "ok.csv", "under.csv", "badcol.csv", "t_ok.yaml",
               "t_fdp.yaml", "mesh.obj", "garbage.obj", "lm_missing.yaml", "adir.yaml", "missing.yaml",
               "n" * 300 + ".yaml"]
_FUZZ_VALUES = ["0", "-1", "0.5", "1e-320", "1e308", "nan", "inf", "-inf", "1:30", "0_4", "abc", "", " ", "1e9",
                "0.0001", "12", "1+2+5B+26", "L12E", "99", "\n", "x" * 300]
_FUZZ_OPTIONS = ["--fps", "--transition", "--hold", "--ramp", "--threshold", "--min-rest", "--tol", "--name",
                 "--intensity", "--solver", "--face", "--resample", "--no-normals", "--landmarks", "-l"]


@st.composite
def _command_lines(draw: st.DrawFn) -> tuple[list[str], str]:
    """A command, a few arguments drawn from good and bad files and values, options with hostile values,
    and an output (the existing ``keep`` file in one of its guises, or a FIFO)."""
    argv = list(draw(st.sampled_from(_FUZZ_COMMANDS)))
    for _ in range(draw(st.integers(0, 3))):
        argv.append(draw(st.one_of(st.sampled_from(_FUZZ_FILES).map(lambda f: "{d}/" + f if "." in f else f),
                                   st.sampled_from(_FUZZ_VALUES))))
    for _ in range(draw(st.integers(0, 3))):
        opt = draw(st.sampled_from(_FUZZ_OPTIONS))
        argv.append(opt)
        if opt not in ("--resample", "--no-normals"):
            argv.append(draw(st.one_of(st.sampled_from(_FUZZ_VALUES),
                                       st.sampled_from(_FUZZ_FILES).map(lambda f: "{d}/" + f))))
    out = draw(st.sampled_from(["keep.yaml", "keep.csv", "keep.fap", "keepdir", "fifo.yaml", "adir.yaml"]))
    if draw(st.booleans()):
        argv += ["-o", "{d}/fuzz/" + out]
    return argv, out


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=_command_lines())
def test_fuzz_the_command_line_keeps_every_promise(case: tuple[list[str], str], files: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """Whatever the command line: exit 0 or 2, never a traceback, an error is one line starting "mien",
    and a failed command leaves the existing output (file or folder) exactly as it was."""
    fuzz = files / "fuzz"
    if not fuzz.exists():
        fuzz.mkdir()
        for name in ("keep.yaml", "keep.csv", "keep.fap"):
            (fuzz / name).write_text(HAPPY)
        (fuzz / "keepdir").mkdir()
        (fuzz / "keepdir" / "inside.yaml").write_text(HAPPY)
        (fuzz / "adir.yaml").mkdir()
        if hasattr(os, "mkfifo"):
            os.mkfifo(fuzz / "fifo.yaml")

    def state() -> dict[str, object]:
        return {str(p.relative_to(fuzz)): (p.read_bytes() if p.is_file() else p.is_dir())
                for p in sorted(fuzz.rglob("*")) if not p.is_fifo()}

    argv, _ = case
    argv = [a.replace("{d}", str(files)) for a in argv]
    before = state()
    rc, _, err = _run(argv, capsys)
    assert rc in (0, 2), (argv, rc, err)
    assert "Traceback" not in err, (argv, err)
    lines = [ln for ln in err.splitlines() if not ln.startswith("mien: warning:")]
    if rc == 2:
        # validate reports each bad file on its own line; every other command fails in one line.
        assert lines and all(ln.startswith("mien") for ln in lines), (argv, err)
        assert len(lines) == 1 or (argv[0] == "validate" and len(lines) < len(argv)), (argv, err)
        assert state() == before, argv
    else:  # a success may write its output; put the scratch folder back for the next case
        import shutil

        for p in fuzz.iterdir():
            if p.is_fifo() or p.name in ("adir.yaml",):
                continue
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()
        for name in ("keep.yaml", "keep.csv", "keep.fap"):
            (fuzz / name).write_text(HAPPY)
        (fuzz / "keepdir").mkdir()
        (fuzz / "keepdir" / "inside.yaml").write_text(HAPPY)


def test_a_face_that_reads_can_be_used_and_save_refuses_what_load_refuses(files: Path, tmp_path: Path) -> None:
    """The face reader's checks are the writer's: a flat mesh, one without triangles, or a degenerate jaw
    axis is refused by save_face before anything is written, with the same field load_face names."""
    import dataclasses

    from facecore.face import load_face

    face = load_face(files / "face.yaml")
    flat = dataclasses.replace(face, rest=face.rest * np.array([1.0, 1.0, 0.0]))
    bare = dataclasses.replace(face, faces=np.zeros((0, 3), dtype=np.int64))
    for bad, field in ((flat, "mesh.vertices: the triangles span"), (bare, "mesh.faces: no triangles")):
        out = tmp_path / "f.yaml"
        with pytest.raises(fc.FileFormatError, match=field):
            save_face(bad, out)
        assert not out.exists()
    rig = face.rig
    assert rig.jaw is not None
    rig.jaw.hinge.axis = np.zeros(3)
    with pytest.raises(fc.FileFormatError, match="jaw.axis: "):
        save_face(face, tmp_path / "g.yaml")
