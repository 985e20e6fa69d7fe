"""Every example in README.md and docs/*.md that a user can run headless runs here, as typed.

The marker convention is in tests/docs_examples.py and docs/writing-docs.md.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import docs_examples as dx
import pytest

DOCS = dx.doc_files()


def _cache_dir() -> str:
    from facecore.head.cache import cache_dir

    return str(cache_dir())


def test_every_shell_and_python_block_is_marked() -> None:
    bad = [msg for p in DOCS for msg in dx.unmarked(p)]
    assert not bad, "mark each block (see docs/writing-docs.md):\n" + "\n".join(bad)


def test_output_blocks_follow_a_run_block() -> None:
    blocks = [b for p in DOCS for b in dx.parse(p)]
    orphans = [b.where for i, b in enumerate(blocks)
               if b.marker == "output" and (i == 0 or blocks[i - 1].marker != "run"
                                            or blocks[i - 1].path != b.path)]
    assert not orphans, f"<!-- output --> blocks must come right after a <!-- run --> block: {orphans}"


def test_the_runner_matches_output_lines_in_order(tmp_path: Path) -> None:
    doc = tmp_path / "x.md"
    doc.write_text("<!-- run -->\n```sh\necho 'a   1.5 ms'; echo b; echo 'c done'\n```\n"
                   "<!-- output -->\n```text\na ... ms\n...\nc done\n```\n"
                   "<!-- run -->\n```sh\necho one\n```\n<!-- output -->\n```\ntwo\n```\n")
    dx.ROOT, root = tmp_path, dx.ROOT
    try:
        first, second = (b for b in dx.parse(doc) if b.marker == "run")
        dx.check_output(first, "a 1.5 ms\nb\nc done\n")
        with pytest.raises(AssertionError, match="does not print"):
            dx.check_output(second, "one\n")
    finally:
        dx.ROOT = root


@pytest.mark.parametrize("path", [p for p in DOCS if any(b.marker == "run" for b in dx.parse(p))],
                         ids=lambda p: p.name)
def test_doc_examples_run(path: Path, tmp_path: Path) -> None:
    done = dx.run_file(path, tmp_path, _cache_dir())
    for b, what in done:
        if what != "ran":
            warnings.warn(f"{b.where}: {what}", stacklevel=1)
    assert any(what == "ran" for _, what in done) or all(w.startswith("skipped") for _, w in done)
