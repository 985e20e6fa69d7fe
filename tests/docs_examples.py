"""Run the examples of README.md and docs/*.md: the helper behind tests/test_docs_examples.py.

The convention (docs/writing-docs.md): an HTML comment on the line before a fenced block says what the block
is for.

- ``<!-- run -->`` before a ``sh`` or ``python`` block: the test suite runs it. Options after a colon,
  space separated: ``needs=node,tools/node_modules`` (skip, saying why, unless each is an executable on
  PATH or, with a ``/``, a path in the repository), ``timeout=SECONDS`` (default 120).
- ``<!-- output -->`` before the block right after a run block: lines the run must print, in this order
  (other lines may come between); ``...`` inside a line matches any text, and a line that is only ``...``
  is a reminder that lines are left out.
- ``<!-- file: NAME -->`` before any block: the block is written to NAME in the example folder, for later
  blocks to use.
- ``<!-- no-run: why -->`` before a ``sh`` or ``python`` block: not run (it needs a window, the network,
  your own mesh...). Every ``sh`` / ``python`` block carries one of these markers (a test checks it).

The blocks of one file run in order in one fresh folder that holds a copy of ``presets/`` and a link to
``tools/``, with ``HOME`` pointing into it (so ``~/.local/share/mien`` is the folder's) and the built-in
head's cache shared with the rest of the test suite.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUN_LANGS = {"sh", "bash", "shell", "console", "python", "py"}
MARKER = re.compile(r"^\s*<!--\s*(run|output|file|no-run)\s*(?::\s*(.*?))?\s*-->\s*$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)(.*)$")
DEFAULT_TIMEOUT = 120.0


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    marker: str | None = None  # run, output, file, no-run
    arg: str = ""
    expected: Block | None = None  # the output block that follows a run block

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"

    @property
    def options(self) -> dict[str, str]:
        out = {}
        for tok in self.arg.split():
            k, _, v = tok.partition("=")
            out[k] = v
        return out


def parse(path: Path) -> list[Block]:
    """Every fenced block of ``path`` with the marker comment on the line before it (if any)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, lang = m.group(1), m.group(2), m.group(3).lower()
        j = i + 1
        body: list[str] = []
        while j < len(lines) and not lines[j].strip().startswith(fence):
            body.append(lines[j][len(indent):] if lines[j].startswith(indent) else lines[j])
            j += 1
        k = i - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        mk = MARKER.match(lines[k]) if k >= 0 else None
        b = Block(path, i + 1, lang, "\n".join(body) + "\n")
        if mk:
            b.marker, b.arg = mk.group(1), (mk.group(2) or "").strip()
        blocks.append(b)
        i = j + 1
    # attach output blocks to the run block before them
    for prev, b in zip(blocks, blocks[1:], strict=False):
        if b.marker == "output" and prev.marker == "run":
            prev.expected = b
    return blocks


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def unmarked(path: Path) -> list[str]:
    """The sh / python blocks of ``path`` that carry no run / no-run / file marker."""
    return [f"{b.where}: a ```{b.lang} block without <!-- run --> or <!-- no-run: why -->"
            for b in parse(path) if b.lang in RUN_LANGS and b.marker is None]


@dataclass
class Sandbox:
    """The folder one doc's examples run in."""

    folder: Path
    env: dict[str, str] = field(default_factory=dict)

    @classmethod
    def make(cls, folder: Path, cache_dir: str) -> Sandbox:
        shutil.copytree(ROOT / "presets", folder / "presets")
        if (ROOT / "tools").is_dir():
            (folder / "tools").symlink_to(ROOT / "tools")
        home = folder / "home"
        home.mkdir()
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("MIEN_", "XDG_CONFIG", "XDG_DATA", "XDG_CACHE"))}
        bindir = str(Path(sys.executable).parent)
        env.update(HOME=str(home), MIEN_CACHE_DIR=cache_dir, PATH=bindir + os.pathsep + env.get("PATH", ""),
                   PYTHONPATH=str(ROOT), COLUMNS="100", PYTHONDONTWRITEBYTECODE="1")
        return cls(folder, env)


def missing_needs(b: Block) -> list[str]:
    need = [x for x in b.options.get("needs", "").split(",") if x]
    return [x for x in need if not ((ROOT / x).exists() if "/" in x else shutil.which(x))]


def run_block(b: Block, box: Sandbox) -> str:
    """Run one block in the sandbox; return its output (stdout then stderr). Raise AssertionError on failure."""
    timeout = float(b.options.get("timeout", DEFAULT_TIMEOUT))
    if b.lang in ("python", "py"):
        cmd = [sys.executable, "-c", b.code]
    else:
        cmd = ["bash", "-e", "-o", "pipefail", "-c", b.code]
    try:
        res = subprocess.run(cmd, cwd=box.folder, env=box.env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"{b.where}: still running after {timeout:g} s") from None
    out = res.stdout + res.stderr
    if res.returncode != 0:
        raise AssertionError(f"{b.where}: the example exits with status {res.returncode}:\n{b.code}\n"
                             f"--- its output ---\n{out[-4000:]}")
    if b.expected is not None:
        check_output(b, out)
    return out


def _pattern(line: str) -> re.Pattern[str]:
    parts = [re.escape(p) for p in line.strip().split("...")]
    body = ".*".join(parts)
    # runs of spaces in the doc match any run of spaces (column alignment varies with the numbers)
    body = re.sub(r"(\\ )+", r"\\s+", body)
    return re.compile(body)


def check_output(b: Block, out: str) -> None:
    assert b.expected is not None
    got = [ln.strip() for ln in out.splitlines()]
    pos = 0
    for want in b.expected.code.splitlines():
        if not want.strip() or want.strip() == "...":
            continue
        pat = _pattern(want)
        for k in range(pos, len(got)):
            if pat.fullmatch(got[k]):
                pos = k + 1
                break
        else:
            raise AssertionError(f"{b.expected.where}: the example at {b.where} does not print\n  {want.strip()}\n"
                                 f"(in this order); it printed:\n{out[-4000:]}")


def run_file(path: Path, folder: Path, cache_dir: str) -> list[tuple[Block, str]]:
    """Run every ``run`` block of ``path`` in order; returns [(block, "ran" | "skipped: why")]."""
    box = Sandbox.make(folder, cache_dir)
    done: list[tuple[Block, str]] = []
    for b in parse(path):
        if b.marker == "file":
            name = b.arg
            assert name and not os.path.isabs(name), f"{b.where}: <!-- file: NAME --> needs a relative NAME"
            target = box.folder / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(b.code, encoding="utf-8")
        elif b.marker == "run":
            miss = missing_needs(b)
            if miss:
                done.append((b, f"skipped: needs {', '.join(miss)}"))
                continue
            run_block(b, box)
            done.append((b, "ran"))
    return done
