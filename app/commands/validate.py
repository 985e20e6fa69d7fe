"""``mien validate FILE...``: check Mien files by their schema id; exit 0 when all are good, else 2.

One line per file: ``FILE: ok (mien/unit@1)`` on stdout, or the problem (file, field, reason) on stderr.
``.fap`` and ``.csv`` files are checked by the readers ``mien import`` uses.
The loader is chosen from the ``schema`` line: ``mien/<kind>@<v>`` is read by ``facecore.load_<kind>``
(``load_unit``, ``load_face``, ``load_rig``, ``load_teach``, and whatever later layers add), so new
facecore kinds need no change here; ``mien/studio`` and ``mien/landmarks`` files use their own readers.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from facecore.errors import FileFormatError, MienError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("validate", help="check Mien files (units, faces, rigs, ...) by their schema")
    p.add_argument("files", metavar="FILE", nargs="+")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the problems")
    p.set_defaults(func=run)


# A top-level schema line near the start of a big file (faces run to hundreds of MB): read it from there
# instead of parsing the whole document twice (here, then in its loader, which checks it again anyway).
_SCHEMA_LINE = re.compile(r"^schema:[ \t]*([\"']?)(mien/[A-Za-z0-9_]+@[0-9]+)\1[ \t]*(?:#.*)?$", re.MULTILINE)
_SNIFF_ABOVE = 1 << 20


def schema_kind(path: Path) -> tuple[str, str]:
    """(schema id, kind) of a file, read with the safe YAML loader; a FileFormatError when there is none."""
    from facecore.yamlio import load_yaml_text, not_a_mapping, read_file_bytes

    with contextlib.suppress(OSError):
        if path.is_file() and path.stat().st_size > _SNIFF_ABOVE:
            with open(path, "rb") as f:
                m = _SCHEMA_LINE.search(f.read(1 << 16).decode("utf-8", errors="replace"))
            if m:
                return m.group(2), m.group(2)[len("mien/"):].partition("@")[0]
    doc = load_yaml_text(read_file_bytes(path), path)
    if not isinstance(doc, dict):
        raise not_a_mapping(doc, path, "schema: mien/<kind>@<version>")
    schema = doc.get("schema")
    if schema is None:
        raise FileFormatError(path, "schema", "missing (a Mien file names its kind: 'schema: mien/<kind>@<version>')")
    if not isinstance(schema, str) or not schema.startswith("mien/") or "@" not in schema:
        raise FileFormatError(path, "schema", f"{schema!r} is not a Mien schema id (like 'mien/unit@1')"[:200])
    return schema, schema[len("mien/"):].partition("@")[0]


# Readers that are not ``facecore.load_<kind>``: "module:function".
_OTHER_READERS = {"studio": "app.studio.document:load_studio", "landmarks": "facecore.meshio:check_landmarks"}


def loader_for(kind: str) -> Callable[..., Any] | None:
    """The reader of ``mien/<kind>`` files: ``facecore.load_<kind>`` or one of ``_OTHER_READERS``."""
    import importlib

    import facecore

    if kind in _OTHER_READERS:
        mod, _, fn_name = _OTHER_READERS[kind].partition(":")
        try:
            return getattr(importlib.import_module(mod), fn_name)  # type: ignore[no-any-return]
        except (ImportError, AttributeError):
            return None
    try:
        fn = getattr(facecore, f"load_{kind}")
    except AttributeError:
        return None
    return fn if callable(fn) else None


def check_file(path: Path) -> tuple[str, list[str]]:
    """Validate one file: (schema id, warnings); raises MienError (one line) when it is bad.

    ``.fap`` and ``.csv`` files (what ``mien import`` reads) are checked by their readers too.
    """
    ext = path.suffix.lower()
    if ext == ".fap" and not path.is_dir():
        from facecore.fap import read_fap

        stream = read_fap(path)
        return f"MPEG-4 FAP, {stream.n_frames} frames at {stream.fps:g} fps", []
    if ext == ".csv" and not path.is_dir():
        from app.export.csv import read_csv

        times, _ = read_csv(path)
        return f"motion CSV, {len(times)} rows", []
    schema, kind = schema_kind(path)
    if kind == "unit":
        from facecore.units import read_unit

        _, warns = read_unit(path)
        return schema, warns
    fn = loader_for(kind)
    if fn is None:
        raise FileFormatError(path, "schema", f"no reader for {schema} in this Mien")
    fn(path)
    return schema, []


def run(args: argparse.Namespace) -> int:
    bad = 0
    for name in args.files:
        path = Path(name)
        try:
            schema, warns = check_file(path)
        except MienError as e:
            bad += 1
            print(f"mien: {e}", file=sys.stderr)
            continue
        except Exception as e:  # a reader bug must still be one line for this file, not a traceback
            bad += 1
            print(f"mien: {path}: cannot be read ({e.__class__.__name__}: {str(e).splitlines()[0] if str(e) else ''})",
                  file=sys.stderr)
            continue
        for w in warns:
            print(f"mien: warning: {w}", file=sys.stderr)
        if not args.quiet:
            print(f"{path}: ok ({schema})")
    return 2 if bad else 0
