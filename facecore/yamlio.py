"""YAML files: safe loading with one-line errors, stable dumping and atomic saves.

Every Mien file is a YAML mapping with ``schema: mien/<kind>@<version>``. Loading uses
``yaml.safe_load`` only (never arbitrary object construction); saving writes a temporary file in the same
folder, fsyncs it and renames it over the target, so a crash mid-save leaves the old file intact.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml

from .errors import FileFormatError

try:  # the C loader is ~10x faster on the large per-vertex arrays of a rig; same safe semantics
    _SafeLoader: Any = yaml.CSafeLoader
    _SafeDumper: Any = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - PyYAML built without libyaml
    _SafeLoader = yaml.SafeLoader
    _SafeDumper = yaml.SafeDumper


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same folder, fsync, rename over the target.

    A crash at any point leaves either the old file or the new one, never a half-written file.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """UTF-8 text twin of :func:`atomic_write_bytes` (newlines written as ``\\n``)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def dump_yaml(doc: Any) -> str:
    """YAML text with the mapping order as given (stable key order), block style, lists of numbers inline."""
    return str(yaml.dump(doc, Dumper=_FlowListDumper, sort_keys=False, allow_unicode=True, width=100))


class _FlowListDumper(_SafeDumper):  # type: ignore[misc]
    """Lists of scalars on one line (``times: [0.0, 0.5]``), everything else block style."""


def _represent_list(dumper: Any, data: list[Any]) -> Any:
    flow = all(isinstance(x, (int, float, str, bool)) or x is None for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_float(dumper: Any, value: float) -> Any:
    # repr() is the shortest string that reads back to the same double: the round trip is exact.
    if value != value:
        text = ".nan"
    elif value in (float("inf"), float("-inf")):
        text = ".inf" if value > 0 else "-.inf"
    else:
        text = repr(float(value))
        if "e" in text and "." not in text.split("e")[0]:
            mant, exp = text.split("e")
            text = f"{mant}.0e{exp}"
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


_FlowListDumper.add_representer(list, _represent_list)
_FlowListDumper.add_representer(tuple, _represent_list)
_FlowListDumper.add_representer(float, _represent_float)


def load_yaml_text(text: str | bytes, path: object = "<string>") -> Any:
    """Parse YAML safely; a syntax error becomes one :class:`FileFormatError` line with the line number."""
    try:
        return yaml.load(text, Loader=_SafeLoader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise FileFormatError(path, where, f"not valid YAML ({e.problem})") from None
    except yaml.YAMLError as e:
        raise FileFormatError(path, "", f"not valid YAML ({str(e).splitlines()[0]})") from None
    except (UnicodeDecodeError, ValueError) as e:
        raise FileFormatError(path, "", f"not readable text ({e.__class__.__name__})") from None
    except RecursionError:
        raise FileFormatError(path, "", "nested too deeply") from None


def read_file_bytes(path: str | os.PathLike[str]) -> bytes:
    """The file's bytes; a missing file or a folder is one :class:`FileFormatError` line."""
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(p, "", "no such file") from None
    except IsADirectoryError:
        raise FileFormatError(p, "", "is a folder, not a file") from None
    except OSError as e:
        raise FileFormatError(p, "", f"cannot read ({e.strerror})") from None


def load_document(path: str | os.PathLike[str], kind: str, versions: tuple[int, ...] = (1,)) -> tuple[
    dict[str, Any], int
]:
    """Read a ``mien/<kind>@<version>`` YAML mapping; return it and its version.

    Raises :class:`FileFormatError` naming the file for a missing file, bad YAML, a document that is not a
    mapping, a missing or foreign ``schema``, or a version this build does not know.
    """
    data = read_file_bytes(path)
    doc = load_yaml_text(data, path)
    return check_schema(doc, path, kind, versions), schema_version(doc, path, kind, versions)


def check_schema(doc: Any, path: object, kind: str, versions: tuple[int, ...] = (1,)) -> dict[str, Any]:
    """``doc`` as a mapping whose ``schema`` is ``mien/<kind>@<v>`` with v in ``versions``."""
    schema_version(doc, path, kind, versions)
    assert isinstance(doc, dict)
    return doc


def schema_version(doc: Any, path: object, kind: str, versions: tuple[int, ...] = (1,)) -> int:
    if not isinstance(doc, dict):
        got = "empty" if doc is None else type(doc).__name__
        raise FileFormatError(path, "", f"expected a mapping with 'schema: mien/{kind}@1', got {got}")
    schema = doc.get("schema")
    if schema is None:
        raise FileFormatError(path, "schema", f"missing (expected 'mien/{kind}@1')")
    if not isinstance(schema, str) or not schema.startswith("mien/") or "@" not in schema:
        raise FileFormatError(path, "schema", f"{schema!r} is not a Mien schema id (expected 'mien/{kind}@1')")
    name, _, ver = schema[len("mien/"):].partition("@")
    if name != kind:
        raise FileFormatError(path, "schema", f"this is a mien/{name} file, expected mien/{kind}")
    try:
        v = int(ver)
    except ValueError:
        raise FileFormatError(path, "schema", f"version {ver!r} is not a number") from None
    if v not in versions:
        known = ", ".join(str(x) for x in versions)
        raise FileFormatError(path, "schema", f"version {v} is not supported (this Mien reads {known})")
    return v
