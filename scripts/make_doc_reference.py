#!/usr/bin/env python3
"""Generate the parts of the docs that are derived from code or measured, so they cannot drift.

    python scripts/make_doc_reference.py            # rewrite the generated parts (what `make docs` runs)
    python scripts/make_doc_reference.py --check    # exit 1 and name each stale file, write nothing
    python scripts/make_doc_reference.py --measure  # measure again first (minutes), then rewrite
    python scripts/make_doc_reference.py --measure-track  # only the tracking closed loop (minutes)

What it writes:

1. ``docs/cli.md``, whole: every command, option and default, read from the argparse parsers of
   ``app.cli.build_parser()``, plus the environment variables and file locations.
2. The controls table in ``docs/model.md``, between ``<!-- gen:controls -->`` and ``<!-- /gen:controls -->``,
   from ``facecore.CONTROLS``; the ARKit-52 table in ``docs/arkit.md`` (``gen:arkit``) from
   ``facecore.arkit``.
3. Measured numbers: ``--measure`` runs ``mien bench --quick --json`` and a few exports and measurements
   and writes them, with the machine they ran on, to ``docs/_generated/bench.json`` and
   ``docs/_generated/measured.json``. Every doc then shows them through markers: inline
   ``<!-- m:KEY -->TEXT<!-- /m -->`` (KEY a key of measured.json's ``values``) and whole tables between
   ``<!-- gen:bench-NAME -->`` and ``<!-- /gen:bench-NAME -->``. Filling never measures, so it is quick and
   deterministic; the test (tests/test_docs_reference.py) checks that every marker holds what the JSON
   says.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
GENERATED = DOCS / "_generated"
MEASURED_JSON = GENERATED / "measured.json"
BENCH_JSON = GENERATED / "bench.json"
REGEN = "python scripts/make_doc_reference.py"  # what to tell a reader whose docs are stale

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


# ------------------------------------------------------------------------------------------ regions


def _region_re(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- gen:{re.escape(name)}[^>]*-->\n)(.*?)(<!-- /gen:{re.escape(name)} -->)", re.S)


def fill_region(text: str, name: str, body: str) -> str:
    """``text`` with the block region ``name`` replaced by ``body`` (which ends with a newline)."""
    pat = _region_re(name)
    if not pat.search(text):
        raise SystemExit(f"make_doc_reference: no region <!-- gen:{name} --> ... <!-- /gen:{name} -->")
    return pat.sub(lambda m: m.group(1) + body + m.group(3), text)


INLINE = re.compile(r"<!-- m:([A-Za-z0-9_.\-]+) -->(.*?)<!-- /m -->", re.S)


def fill_inline(text: str, values: dict[str, dict[str, object]], where: str) -> str:
    def one(m: re.Match[str]) -> str:
        key = m.group(1)
        if key not in values:
            raise SystemExit(f"make_doc_reference: {where}: <!-- m:{key} --> is not a key of "
                             f"{MEASURED_JSON.relative_to(ROOT)} (run {REGEN} --measure)")
        return f"<!-- m:{key} -->{values[key]['text']}<!-- /m -->"

    return INLINE.sub(one, text)


# ------------------------------------------------------------------------------------- controls table


def controls_table() -> str:
    import facecore as fc

    unit_words = {"deg": "degrees", "fraction of length": "fraction of the muscle's length"}
    lines = ["| # | group | control | paper | range | unit | what it does |", "|---|---|---|---|---|---|---|"]
    for s in fc.CONTROLS:
        paper, desc = s.paper, s.description
        if re.fullmatch(r"dm\d+", desc):  # facecore.controls builds the muscles' specs with these swapped
            paper, desc = desc, paper
        paper = paper.replace("dm", "Δm").replace("theta_v", "θ vertical").replace("theta_h", "θ horizontal")
        rng = f"{s.lo:g} … {s.hi:g}".replace("-", "−")
        lines.append(f"| {s.index + 1} | {s.group} | `{s.name}` | {paper} | {rng} | "
                     f"{unit_words.get(s.unit, s.unit)} | {desc} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------- cli.md

ENVIRONMENT = """\
| variable | what | default |
|---|---|---|
| `MIEN_CONFIG_DIR` | the studio's config folder: `layout.ini` (the panel layout), `recent.json` (recent documents) | `$XDG_CONFIG_HOME/mien`, else `~/.config/mien` (macOS `~/Library/Application Support/mien`, Windows `%APPDATA%\\\\mien`) |
| `MIEN_DATA_DIR` | the studio's data folder: `autosave.yaml` (unsaved work, every 20 s), `units/` (units saved from the studio, ADD / MUL results) | `$XDG_DATA_HOME/mien`, else `~/.local/share/mien` (macOS `~/Library/Application Support/mien`, Windows `%LOCALAPPDATA%\\\\mien`) |
| `MIEN_CACHE_DIR` | the built-in head's cache (`head-v<version>-<hash>.npz`, rebuilt in about a second when missing or stale) | `$XDG_CACHE_HOME/mien`, else `~/.cache/mien` (macOS `~/Library/Caches/mien`, Windows `%LOCALAPPDATA%\\\\mien\\\\cache`) |
| `MIEN_NO_JIT` | set to `1` to run the CPU forward model on numpy alone instead of its compiled numba loops (the same model, several times slower; for comparing or where numba misbehaves) | unset |
| `MIEN_PASSES` | `gpu` or `cpu`: where renderers that choose for themselves (`mien render`, `sheet`, datasets, the studio's View > Deform on > Auto) run the deformation, normal and wrinkle passes; `auto` or unset: on the CPU where the OpenGL is a software rasteriser such as llvmpipe, as shaders on a GPU | unset (auto) |
| `MIEN_STUDIO_RAISE` | set (to anything) to let an exception inside the studio's frame loop propagate instead of becoming a message: for debugging | unset |
| `XDG_CONFIG_HOME`, `XDG_DATA_HOME`, `XDG_CACHE_HOME` | the usual XDG bases, used when the `MIEN_*` variable is unset (Linux) | |
| `DISPLAY` / `WAYLAND_DISPLAY` | the studio needs one (run it under `xvfb-run -a` on a machine without a display); `mien render`, `sheet`, `export` and the rest never do (EGL) | |
| `COLUMNS` | read by `argparse` for the width of `--help` | the terminal's |
"""  # noqa: E501

FILES = """\
| file | where | written by |
|---|---|---|
| studio layout | `$MIEN_CONFIG_DIR/layout.ini` | the studio on exit (*View > Restore default layout* resets it) |
| recent documents | `$MIEN_CONFIG_DIR/recent.json` | the studio, on open and save (at most 10) |
| autosave | `$MIEN_DATA_DIR/autosave.yaml` | the studio, every 20 s while there are unsaved changes; offered for recovery at the next start, removed on a clean exit or save |
| your units | `$MIEN_DATA_DIR/units/NAME.yaml` | *Save as unit*, the Library's ADD and MUL |
| built-in head cache | `$MIEN_CACHE_DIR/head-v<version>-<hash>.npz` | any command on first use; the key hashes the generator's and rig template's source, so a change rebuilds it |
| compiled forward model and solver loops | numba's cache: `facecore/__pycache__/*.nbi, *.nbc` and `facecore/solve/__pycache__/` beside the source (or numba's user cache when those folders are read-only) | `make` once after installing, else the first CPU frame, drag or solve of a fresh install (tens of seconds on a small machine); numba recompiles when the source changes |
| presets | `presets/` in a clone, `app/_data/presets/` in an installed wheel | `scripts/make_presets.py` |

A unit argument that is not a file is looked up as a preset name (`mien render happy` reads
`presets/happy.yaml`).
"""  # noqa: E501


def _fmt_default(a: argparse.Action) -> str:
    if isinstance(a, (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._HelpAction,
                      argparse._VersionAction)) or a.required:
        return ""
    d = a.default
    if d is None or d == argparse.SUPPRESS or d == []:
        return ""
    if isinstance(d, (list, tuple)):
        return " ".join(f"`{x}`" for x in d)
    return f"`{d:g}`" if isinstance(d, float) else f"`{d}`"


def _cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _arg_row(a: argparse.Action) -> str:
    if a.option_strings:
        names = ", ".join(f"`{o}`" for o in a.option_strings)
        if a.nargs != 0:
            meta = a.metavar if a.metavar is not None else a.dest.upper()
            if a.choices is not None and a.metavar is None:
                meta = "{" + ",".join(str(c) for c in a.choices) + "}"
            if isinstance(meta, tuple):
                meta = " ".join(meta)
            suffix = {"+": f" {meta} [{meta} ...]", "*": f" [{meta} ...]", "?": f" [{meta}]"}.get(
                str(a.nargs), f" {meta}")
            names = f"{names} `{suffix.strip()}`"
    else:
        names = f"`{a.metavar or a.dest}`"
    help_ = (a.help or "").replace("%(default)s", str(a.default)).replace("%%", "%")
    if a.required and a.option_strings:
        help_ = ("required. " + help_).strip()
    choices = ""
    if a.choices is not None and not isinstance(a, argparse._SubParsersAction):
        choices = ", ".join(f"`{c}`" for c in a.choices)
    return f"| {names} | {_cell(help_)} | {_fmt_default(a)} | {choices} |"


def _subparsers(p: argparse.ArgumentParser) -> tuple[argparse._SubParsersAction, dict[str, str]] | None:
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            helps = {c.dest: c.help or "" for c in a._choices_actions}
            return a, helps
    return None


def _command_section(p: argparse.ArgumentParser, title: str, help_: str, depth: int, out: list[str]) -> None:
    out.append(f"{'#' * depth} `{title}`\n")
    if help_:
        out.append(help_[0].upper() + help_[1:] + ".\n")
    out.append("```text\n" + p.format_usage().strip() + "\n```\n")
    if p.description:
        out.append(p.description.strip() + "\n")
    rows = [a for a in p._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
    if rows:
        out.append("| argument | what | default | choices |\n|---|---|---|---|")
        out.extend(_arg_row(a) for a in rows)
        out.append("")
    sub = _subparsers(p)
    if sub is not None:
        action, helps = sub
        for name, child in action.choices.items():
            _command_section(child, f"{title} {name}", helps.get(name, ""), depth + 1, out)


def cli_md() -> str:
    """docs/cli.md as the parsers describe it now."""
    os.environ["COLUMNS"] = "100"  # argparse wraps usage lines at the terminal width: fix it
    from app.cli import build_parser

    parser = build_parser()
    out = [
        "# Command-line reference",
        "",
        f"<!-- Generated by scripts/make_doc_reference.py from app/cli.py and app/commands/: do not edit. "
        f"Remake it with `{REGEN}` (or `make docs`). -->",
        "",
        "Every command, option and default of `mien`, read from its argument parsers. `mien COMMAND --help`",
        "prints the same. A unit argument (`UNIT.yaml`) is a `mien/unit@1` file or a preset name. Every",
        "command checks its input first; a user error is one line, `mien: FILE: FIELD: reason`, and exit",
        "status 2; a bad command line is one line and exit status 2 too. Saves are atomic. The model the",
        "commands work on is described in [model.md](model.md).",
        "",
        "```text",
        parser.format_usage().strip(),
        "```",
        "",
        "`mien` with no command opens the studio. Options of `mien` itself:",
        "",
        "| argument | what | default | choices |",
        "|---|---|---|---|",
    ]
    out += [_arg_row(a) for a in parser._actions if not isinstance(a, argparse._SubParsersAction)]
    out.append("")
    sub = _subparsers(parser)
    assert sub is not None
    action, helps = sub
    out.append("Commands: " + ", ".join(f"[`{n}`](#mien-{n})" for n in action.choices) + ".\n")
    for name, child in action.choices.items():
        _command_section(child, f"mien {name}", helps.get(name, ""), 2, out)
    groups = _bench_groups()
    out += ["## Benchmark groups (`mien bench --only`)", "",
            "`--only TEXT` runs the row groups whose module name (in `app/benchmarks/`) contains TEXT: "
            + ", ".join(f"`{g}`" for g in groups) + ". `--quick` runs fewer repeats and sizes; the studio "
            "group needs a display (`xvfb-run -a`).", ""]
    out += ["## Environment variables", "", ENVIRONMENT, "## Files", "", FILES]
    return "\n".join(out).rstrip("\n") + "\n"


def _bench_groups() -> list[str]:
    import pkgutil

    import app.benchmarks as pkg

    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__))


# ------------------------------------------------------------------------------------ measurements


def machine() -> dict[str, object]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "date": datetime.date.today().isoformat()}


def _mien(*args: str, cwd: str) -> str:
    exe = Path(sys.executable).with_name("mien")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "app"]
    res = subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, check=True)
    return res.stdout + res.stderr


def _v(value: float, text: str, source: str) -> dict[str, object]:
    return {"value": value, "text": text, "source": source}


def measure_exports(values: dict[str, dict[str, object]]) -> None:
    """The glTF sizes and errors the docs quote: baked (``--baked``) and skinned (the default)."""
    with tempfile.TemporaryDirectory() as tmp:
        for preset, extra, key in (("yawn", [], "yawn"), ("yawn", ["--no-normals"], "yawn_no_normals"),
                                   ("happy", [], "happy")):
            out = _mien("export", preset, "-o", f"{key}.glb", "--baked", *extra, cwd=tmp)
            m = re.search(r"\(([\d.]+) MB: (\d+) keys, \d+ muscle \+ (\d+) rotation targets.*?"
                          r"baking error ([\d.e+-]+)", out)
            assert m, out
            cmd = f"mien export {preset} -o {key}.glb --baked {' '.join(extra)}".strip()
            values[f"glb.{key}.mb"] = _v(float(m.group(1)), f"{m.group(1)} MB", cmd)
            values[f"glb.{key}.keys"] = _v(int(m.group(2)), m.group(2), cmd)
            values[f"glb.{key}.rotation_targets"] = _v(int(m.group(3)), m.group(3), cmd)
            values[f"glb.{key}.baking_error"] = _v(float(m.group(4)), m.group(4), cmd)
        for preset, key in ((None, "face"), ("yawn", "yawn"), ("happy", "happy")):
            args = ["export", *([preset] if preset else []), "-o", f"skinned_{key}.glb"]
            out = _mien(*args, cwd=tmp)
            m = re.search(r"\(([\d.]+) MB: (\d+) frames?, 26 muscle targets, (\d+) joints \((\d+) animated "
                          r"channels\).*?skinning error ([\d.]+) mm", out)
            assert m, out
            cmd = "mien " + " ".join(args)
            values[f"skinned.{key}.mb"] = _v(float(m.group(1)), f"{m.group(1)} MB", cmd)
            values[f"skinned.{key}.frames"] = _v(int(m.group(2)), m.group(2), cmd)
            values[f"skinned.{key}.joints"] = _v(int(m.group(3)), m.group(3), cmd)
            values[f"skinned.{key}.channels"] = _v(int(m.group(4)), m.group(4), cmd)
            values[f"skinned.{key}.error_mm"] = _v(float(m.group(5)), f"{m.group(5)} mm", cmd)


#: ICT-FaceKit's neutral head, for the closed loop on a second head (tests/conftest.py's ``ict_face``).
ICT_OBJ = ROOT.parent / "shared" / "meshes" / "ict_facekit" / "generic_neutral_mesh.obj"
ICT_LANDMARKS = ROOT / "tests" / "data" / "ict_facekit.landmarks.yaml"
ICT_KEPT = 24591  # its own parts; the helper shells and lashes after them would hide the eyes


def measure_track(values: dict[str, dict[str, object]]) -> None:
    """The closed loop of docs/track.md (tests/test_track_loop.py's clips and criteria) on the built-in
    head and on the ICT head: ``track.HEAD.CLIP.CONTROL.corr|key|deg`` and ``track.HEAD.CLIP.still``.
    Needs EGL and the detector (MIEN_LANDMARK_PYTHON); a few minutes."""
    import facecore as fc
    from app.cli import main as mien
    from app.track.clips import facs_clip, speech_turn_clip
    from app.track.loop import closed_loop, criteria, write_head_ply

    units = {"facs": facs_clip(0), "speech": speech_turn_clip()}
    with tempfile.TemporaryDirectory() as tmp:
        write_head_ply(ICT_OBJ, Path(tmp) / "ict.ply", ICT_KEPT)
        face_yaml = str(Path(tmp) / "ict.face.yaml")
        assert mien(["rig", str(Path(tmp) / "ict.ply"), "--landmarks", str(ICT_LANDMARKS), "-o", face_yaml]) == 0
        for head, face in (("builtin", fc.default_face()), ("ict", fc.load_face(face_yaml))):
            folder = Path(tmp) / head
            folder.mkdir()
            got = criteria(closed_loop(face, units, folder), units)
            src = f"app.track.loop.criteria on the {head} head (tests/test_track_loop.py's clips)"
            for key, v in got.items():
                unit = key.rsplit(".", 1)[-1]
                text = {"corr": f"{v:.2f}", "key": f"{v:.1f} %", "deg": f"{v:.2f}", "still": f"{v:.2f} %"}[unit]
                values[f"track.{head}.{key}"] = _v(round(v, 4), text, src)
    track_summary(values)


#: The controls docs/track.md names on their own; the summary covers the other muscles the facs clip moves.
TRACK_NAMED = ("jaw_open", "eyelid_l", "eyelid_r", "zygomatic_major_l", "zygomatic_major_r", "orbicularis_oris")


def track_summary(values: dict[str, dict[str, object]]) -> None:
    """From the closed loop's correlations, per head, the other muscles of the facs clip:
    ``track.HEAD.facs.others.{min,max,met,n}``."""
    for head in ("builtin", "ict"):
        corr = {k.split(".")[3]: float(v["value"]) for k, v in values.items()  # type: ignore[arg-type]
                if k.startswith(f"track.{head}.facs.") and k.endswith(".corr")}
        others = [c for name, c in corr.items() if name not in TRACK_NAMED]
        if not others:
            continue
        src = f"the facs clip's correlations on the {head} head, less {', '.join(TRACK_NAMED)}"
        values[f"track.{head}.facs.others.min"] = _v(min(others), f"{min(others):.2f}", src)
        values[f"track.{head}.facs.others.max"] = _v(max(others), f"{max(others):.2f}", src)
        met = sum(c >= 0.9 for c in others)
        values[f"track.{head}.facs.others.met"] = _v(met, str(met), src + ", at least 0.9")
        values[f"track.{head}.facs.others.n"] = _v(len(others), str(len(others)), src)


def measure() -> None:
    """Run the measurements (minutes) and write docs/_generated/measured.json and bench.json."""
    import facecore as fc
    from facecore import fap
    from facecore.deform import LINEAR_NAMES

    GENERATED.mkdir(exist_ok=True)
    values: dict[str, dict[str, object]] = {}
    face = fc.default_face()
    u = fap.fapu(face)
    src = "facecore.fap.fapu(facecore.default_face()) x 1024"
    for key, metres in (("IRISD0", u.irisd), ("ES0", u.es), ("ENS0", u.ens), ("MNS0", u.mns), ("MW0", u.mw)):
        mm = float(metres) * 1024 * 1000
        values[f"fapu.{key}"] = _v(mm, f"{mm:.1f} mm", src)
    vis = fap.FapMapping(face).visibility()
    for name, v in zip(LINEAR_NAMES, vis, strict=True):
        if name.endswith("_r"):
            continue
        values[f"fap_visibility.{name.removesuffix('_l')}"] = _v(
            float(v), f"{float(v):.3f}", "facecore.fap.FapMapping(default_face()).visibility()")
    others = [float(v) for n, v in zip(LINEAR_NAMES, vis, strict=True)
              if n.removesuffix("_l").removesuffix("_r") not in ("nasalis", "levator_labii_nasi", "mentalis")]
    values["fap_visibility.others_min"] = _v(min(others), f"{min(others):.2f}", "the smallest of the rest")
    values["head.vertices"] = _v(len(face.rest), f"{len(face.rest):,}".replace(",", " "), "len(face.rest)")
    values["head.masks"] = _v(len(face.rig.masks), str(len(face.rig.masks)), "len(face.rig.masks)")
    n_windows = len(face.rig.muscles) + len(face.rig.sphincters)
    values["head.windows"] = _v(n_windows, str(n_windows), "muscles + sphincters of the built-in rig")
    from facecore import template

    values["template.mask_slots"] = _v(template.MASK_SLOTS, str(template.MASK_SLOTS), "template.MASK_SLOTS")
    from app.render import packing

    values["packing.uniforms"] = _v(len(packing.DEFORM_UNIFORMS), str(len(packing.DEFORM_UNIFORMS)),
                                    "len(DEFORM_UNIFORMS)")
    values["packing.attributes"] = _v(len(packing.DEFORM_ATTRIBUTES), str(len(packing.DEFORM_ATTRIBUTES)),
                                      "len(DEFORM_ATTRIBUTES)")
    measure_exports(values)
    measure_track(values)
    with tempfile.TemporaryDirectory() as tmp:
        bench_cmd = ["bench", "--quick", "--json", str(Path(tmp) / "bench.json")]
        env_cmd = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24"] if not os.environ.get("DISPLAY") else []
        exe = Path(sys.executable).with_name("mien")
        subprocess.run([*env_cmd, str(exe), *bench_cmd], check=True, capture_output=True)
        bench = json.loads((Path(tmp) / "bench.json").read_text())
    info = machine()
    bench = {"machine": info, "command": "mien bench --quick --json FILE", **bench}
    BENCH_JSON.write_text(json.dumps(bench, indent=2) + "\n")
    MEASURED_JSON.write_text(json.dumps({"machine": info, "values": values}, indent=2, sort_keys=True) + "\n")


# ------------------------------------------------------------------------------------ bench tables


def _bench_rows() -> dict[str, dict[str, object]]:
    doc = json.loads(BENCH_JSON.read_text())
    return {str(r["name"]): r for r in doc["results"]}


def _machine_line(doc_path: Path) -> str:
    m = json.loads(BENCH_JSON.read_text())["machine"]
    rows = _bench_rows()
    gl = next((n.split(": ", 1)[1] for n in rows if n.startswith("gpu renderer:")), "no GL")
    rel = os.path.relpath(BENCH_JSON, doc_path.parent)
    return (f"*Measured by `mien bench --quick` on {m['date']}: {m['cpu']}, {m['cores']} cores, "
            f"{m['system']}, GL {gl}; a machine shared with other jobs, so read ratios, not milliseconds "
            f"([raw rows]({rel}); remake with `{REGEN} --measure`).*\n")


def _num(rows: dict[str, dict[str, object]], name: str, fmt: str = "{:.1f}") -> str:
    r = rows.get(name)
    return "—" if r is None else fmt.format(float(r["value"]))  # type: ignore[arg-type]


def bench_gpu(doc_path: Path) -> str:
    rows = _bench_rows()
    out = [_machine_line(doc_path),
           "| at 1280x720, built-in head | ms | vs unchanged |", "|---|---|---|"]
    base = rows.get("gpu frame, unchanged face (draw only)")
    for label, name in (("frame, unchanged face (draw only)", "gpu frame, unchanged face (draw only)"),
                        ("frame, controls changed (deform + normals + draw)",
                         "gpu frame, controls changed (deform + normals + draw)"),
                        ("frame with the whole muscle loop in the drawing vertex shader",
                         "gpu frame, muscle loop in the drawing vertex shader")):
        r = rows.get(name)
        ratio = "—" if r is None or base is None else f"{float(r['value']) / float(base['value']):.2f}"  # type: ignore[arg-type]
        out.append(f"| {label} | {_num(rows, name, '{:.0f}')} | {ratio} |")
    out += ["", "| deformation pass alone | GPU | GPU + normal pass | CPU `facecore.deform` | CPU / GPU |",
            "|---|---|---|---|---|"]
    # the bench's three sizes in its order (the middle one is the built-in head, whatever its vertex count)
    prefix = "gpu deform pass alone, "
    sizes = [name[len(prefix):].split(" vertices")[0] for name in rows if name.startswith(prefix)]
    labels = ("synthetic face", "the built-in head", "the head subdivided twice")
    for size, label in zip(sizes, labels, strict=False):
        n = rows[f"gpu deform pass alone, {size} vertices"]["note"]
        verts = str(n).split(" vertices")[0]
        out.append(f"| {verts} vertices ({label}) | {_num(rows, f'gpu deform pass alone, {size} vertices')} ms | "
                   f"{_num(rows, f'gpu deform + normal passes, {size} vertices')} ms | "
                   f"{_num(rows, f'cpu facecore.deform, {size} vertices')} ms | "
                   f"{_num(rows, f'gpu deform pass speed-up vs cpu, {size} vertices', '{:.2f}')} |")
    return "\n".join(out) + "\n"


def bench_solve(doc_path: Path) -> str:
    rows = _bench_rows()
    p = "solve round trip {} {} (built-in head)"
    moved = rows.get("solve round trip lsq median error, moved points (built-in head)", {}).get("note", "")
    n_states = rows.get(p.format("lsq", "median point error"), {}).get("note", "")
    out = [_machine_line(doc_path), "| figure | lsq | paper |", "|---|---|---|",
           "| yawn taught from its points: worst jaw_open / eyelid error over the 5 keys | "
           f"{_num(rows, 'teach yawn worst jaw/eyelid error lsq (built-in head)', '{:.3f}')} | "
           f"{_num(rows, 'teach yawn worst jaw/eyelid error paper (built-in head)', '{:.3f}')} |"]
    for label, what, fmt in (
            (f"random reachable states round trip ({str(n_states).split(' (')[0]}): median point error, "
             "% of mouth width", "median point error", "{:.3f}"),
            ("… 95th percentile", "p95 point error", "{:.2f}"),
            ("… max", "max point error", "{:.2f}"),
            (f"… median over the points the state moved ({str(moved)})", "median error, moved points", "{:.2f}"),
            ("… 95th percentile over the moved points", "p95 error, moved points", "{:.2f}")):
        lsq, paper = _num(rows, p.format("lsq", what), fmt), _num(rows, p.format("paper", what), fmt)
        out.append(f"| {label} | {lsq} | {paper} |")
    out.append("| one drag step, one point moved and the others held: median, ms | "
               f"{_num(rows, 'solve drag step lsq median (built-in head)', '{:.1f}')} | "
               f"{_num(rows, 'solve drag step paper median (built-in head)', '{:.1f}')} |")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------- the whole

BENCH_REGIONS: dict[str, Callable[[Path], str]] = {"bench-gpu": bench_gpu, "bench-solve": bench_solve}


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def expected() -> dict[Path, str]:
    """Every generated file's content as it should be now: {path: text}."""
    out: dict[Path, str] = {DOCS / "cli.md": cli_md()}
    values = json.loads(MEASURED_JSON.read_text())["values"] if MEASURED_JSON.exists() else {}
    for path in doc_files():
        if path.name == "cli.md" or not path.exists():
            continue
        text = path.read_text(encoding="utf-8")
        new = text
        if _region_re("controls").search(new):
            new = fill_region(new, "controls", controls_table())
        if _region_re("arkit").search(new):  # docs/arkit.md: the ARKit-52 table of facecore/arkit.py
            from facecore.arkit import table_markdown

            new = fill_region(new, "arkit", table_markdown())
        for name, fn in BENCH_REGIONS.items():
            if _region_re(name).search(new):
                new = fill_region(new, name, fn(path))
        new = fill_inline(new, values, str(path.relative_to(ROOT)))
        if new != text:
            out[path] = new
    return out


def stale() -> list[Path]:
    """The generated files whose content differs from what the generator makes now."""
    return [p for p, text in expected().items() if not p.exists() or p.read_text(encoding="utf-8") != text]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 naming each stale file")
    ap.add_argument("--measure", action="store_true", help="measure first (mien bench --quick, exports)")
    ap.add_argument("--measure-exports", action="store_true",
                    help="measure the glTF exports again only (a minute), keeping the other numbers")
    ap.add_argument("--measure-track", action="store_true",
                    help="measure the tracking closed loop again only (minutes), keeping the other numbers")
    args = ap.parse_args(argv)
    if args.measure:
        measure()
    elif args.measure_exports or args.measure_track:
        doc = json.loads(MEASURED_JSON.read_text())
        if args.measure_exports:
            measure_exports(doc["values"])
        if args.measure_track:
            doc["values"] = {k: v for k, v in doc["values"].items() if not k.startswith("track.")}
            measure_track(doc["values"])
        doc["machine"] = machine()
        MEASURED_JSON.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    if args.check:
        bad = stale()
        for p in bad:
            print(f"{p.relative_to(ROOT)}: out of date; run `{REGEN}`", file=sys.stderr)
        return 1 if bad else 0
    for p, text in expected().items():
        if not p.exists() or p.read_text(encoding="utf-8") != text:
            p.write_text(text, encoding="utf-8")
            print(f"wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
