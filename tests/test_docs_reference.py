"""The generated parts of the docs (scripts/make_doc_reference.py) are what the generator makes now."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("make_doc_reference", ROOT / "scripts" / "make_doc_reference.py")
assert _spec and _spec.loader
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)

HOW = ("run `.venv/bin/python scripts/make_doc_reference.py` (or `make docs`) and commit the result; "
       "it rewrites docs/cli.md from the argparse parsers and the generated regions of docs/*.md")


def _first_difference(a: str, b: str) -> str:
    for i, (x, y) in enumerate(zip(a.splitlines(), b.splitlines(), strict=False)):
        if x != y:
            return f"line {i + 1}:\n  committed: {x}\n  generated: {y}"
    return "the line counts differ"


def test_cli_md_matches_the_parsers() -> None:
    want = gen.cli_md()
    have = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert have == want, f"docs/cli.md is out of date ({_first_difference(have, want)}); {HOW}"


def test_controls_table_matches_facecore() -> None:
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    m = gen._region_re("controls").search(text)
    assert m, "docs/model.md lost its <!-- gen:controls --> region"
    want = gen.controls_table()
    assert m.group(2) == want, f"the controls table in docs/model.md is out of date " \
                               f"({_first_difference(m.group(2), want)}); {HOW}"


def test_every_generated_region_is_current() -> None:
    stale = [str(p.relative_to(ROOT)) for p in gen.stale()]
    assert not stale, f"out of date: {', '.join(stale)}; {HOW}"


def test_measured_numbers_name_their_source_and_machine() -> None:
    doc = json.loads(gen.MEASURED_JSON.read_text())
    assert {"cpu", "cores", "date"} <= set(doc["machine"])
    for key, v in doc["values"].items():
        assert {"value", "text", "source"} <= set(v), key
    bench = json.loads(gen.BENCH_JSON.read_text())
    assert {"cpu", "cores", "date"} <= set(bench["machine"]) and bench["results"]
    used = {k for p in gen.doc_files() for k in gen.INLINE.findall(p.read_text(encoding="utf-8"))}
    assert used, "no doc uses a measured number"


def test_every_mien_environment_variable_is_in_cli_md() -> None:
    names: set[str] = set()
    for folder in ("app", "facecore"):
        for p in (ROOT / folder).rglob("*.py"):
            names |= set(re.findall(r"environ(?:\.get)?\s*[\[(]\s*[\"'](MIEN_[A-Z0-9_]+)", p.read_text("utf-8")))
    assert names, "found no MIEN_* environment variables: did the pattern break?"
    cli = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    missing = sorted(n for n in names if f"`{n}`" not in cli)
    assert not missing, (f"environment variables read by the code but not in docs/cli.md: {missing}; add them "
                         f"to ENVIRONMENT in scripts/make_doc_reference.py, then {HOW}")


def test_no_doc_points_outside_the_repository() -> None:
    bad = []
    for p in gen.doc_files():
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"SPEC(\.md)?\b|TECH_NOTES", line):
                bad.append(f"{p.relative_to(ROOT)}:{i}")
    assert not bad, f"these cite SPEC.md / TECH_NOTES, which users do not have; link docs/model.md: {bad}"
