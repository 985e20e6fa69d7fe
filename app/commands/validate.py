"""``mien validate FILE...``: check Mien files by their schema id; exit 0 when all are good, else 2.

One line per file: ``FILE: ok (mien/unit@1)`` on stdout, or the problem (file, field, reason) on stderr.
The loader is chosen from the ``schema`` line: ``mien/<kind>@<v>`` is read by ``facecore.load_<kind>``
(``load_unit``, ``load_face``, ``load_rig``, ``load_teach``, and whatever later layers add), so new
facecore kinds need no change here; ``mien/studio`` and ``mien/landmarks`` files use their own readers.
"""

from __future__ import annotations

import argparse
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


def schema_kind(path: Path) -> tuple[str, str]:
    """(schema id, kind) of a file, read with the safe YAML loader; a FileFormatError when there is none."""
    from facecore.yamlio import load_yaml_text, read_file_bytes

    doc = load_yaml_text(read_file_bytes(path), path)
    if not isinstance(doc, dict):
        got = "empty" if doc is None else type(doc).__name__
        raise FileFormatError(path, "", f"expected a mapping with a 'schema: mien/<kind>@<version>' line, got {got}")
    schema = doc.get("schema")
    if not isinstance(schema, str) or not schema.startswith("mien/") or "@" not in schema:
        raise FileFormatError(path, "schema", f"missing or not a Mien schema id ({schema!r})")
    return schema, schema[len("mien/"):].partition("@")[0]


# Readers that are not ``facecore.load_<kind>``: "module:function".
_OTHER_READERS = {"studio": "app.studio.document:load_studio", "landmarks": "facecore.meshio:read_landmarks"}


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
    """Validate one file: (schema id, warnings); raises MienError (one line) when it is bad."""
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
