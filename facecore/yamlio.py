"""YAML files: safe loading with one-line errors, stable dumping and atomic saves.

Every Mien file is a YAML mapping with ``schema: mien/<kind>@<version>``. Loading uses
``yaml.safe_load`` only (never arbitrary object construction); saving writes a temporary file in the same
folder, fsyncs it and renames it over the target, so a crash mid-save leaves the old file intact.

Four YAML traps are closed on the way in, because each one silently changes what a user wrote or breaks
the code that reads it:

1. ``1e-5`` and ``2.5e3`` (no dot, or no exponent sign) are floats here, as in YAML 1.2 and every other
   language, not the strings YAML 1.1 makes of them.
2. A mapping key that reads as a float keeps its text: ``2.10: [...]`` is the feature point "2.10", not the
   float 2.1 (which would be the chin, "2.1").
3. A key given twice in one mapping is an error naming the line, not a silent overwrite.
4. An integer beyond 64 bits is an error naming the line: no Mien field holds one, and numpy cannot take
   it (an OverflowError deep inside a reader instead of a message).
5. Numbers are YAML 1.2 numbers only: a sexagesimal ``1:30`` (YAML 1.1 reads 90), an underscored ``1_000``,
   a leading-zero octal ``017`` (YAML 1.1 reads 15) and a binary ``0b101`` are errors saying so, not
   numbers that differ from what the user meant.

Long flow lists of plain numbers (a unit's channels, a face's vertices) are read by a fast path that reads
exactly what the YAML parser would (same numbers, same int or float types), about 10x faster: loading a
unit is linear in its size and takes seconds for a million keys.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import FileFormatError, MienError, OutputError

try:  # the C loader is ~10x faster on the large per-vertex arrays of a rig; same safe semantics
    _SafeLoader: Any = yaml.CSafeLoader
    _SafeDumper: Any = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - PyYAML built without libyaml
    _SafeLoader = yaml.SafeLoader
    _SafeDumper = yaml.SafeDumper

# Files larger than this are not Mien documents (a 1M-vertex face is about 200 MB); refusing them early
# beats running out of memory.
MAX_FILE_BYTES = 1 << 30

_FLOAT_TAG = "tag:yaml.org,2002:float"
# YAML 1.2 floats that YAML 1.1 reads as strings: an exponent without a dot or without a sign.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$")


class _Refused(yaml.MarkedYAMLError):
    """Valid YAML that a Mien file may not hold (a repeated key, a huge integer); ``problem`` says why and
    ``problem_mark`` where."""


_INT_LIMIT = 1 << 63


class _Loader(_SafeLoader):  # type: ignore[misc]
    """The safe loader with the three fixes of the module docstring."""

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        if not isinstance(node, yaml.MappingNode):
            raise yaml.constructor.ConstructorError(None, None, f"expected a mapping, found {node.id}",
                                                    node.start_mark)
        # Merge keys (<<) legitimately repeat keys; Mien files do not use them, so only check without.
        merged = any(k.tag == "tag:yaml.org,2002:merge" for k, _ in node.value)
        self.flatten_mapping(node)
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if (isinstance(key_node, yaml.ScalarNode) and key_node.tag == _FLOAT_TAG
                    and not key_node.style):
                key: Any = key_node.value  # keep "2.10" apart from "2.1"
            else:
                key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError("while constructing a mapping", node.start_mark,
                                                        "found unhashable key", key_node.start_mark) from None
            if key in out and not merged:
                raise _Refused(None, None, f"key {_short(key)} is given twice (the second would replace "
                               f"the first)", key_node.start_mark)
            out[key] = self.construct_object(value_node, deep=deep)
        return out

    def construct_yaml_int(self, node: Any) -> int:
        _check_yaml12(node)
        value = int(super().construct_yaml_int(node))
        if not -_INT_LIMIT <= value < _INT_LIMIT:
            raise _Refused(None, None, f"the integer {_short(node.value)} is too large (more than 64 bits)",
                           node.start_mark)
        return value


    def construct_yaml_float(self, node: Any) -> float:
        _check_yaml12(node)
        return float(super().construct_yaml_float(node))


def _check_yaml12(node: Any) -> None:
    """Refuse the YAML 1.1 number forms that YAML 1.2 reads differently or not at all (module docstring)."""
    text = str(node.value)
    digits = text.lstrip("+-")
    if ":" in text:
        reason = (f"{_short(text)} is a YAML 1.1 base-60 (sexagesimal) number, not a YAML 1.2 one: write "
                  f"the plain number (seconds, not minutes:seconds)")
    elif "_" in text:
        reason = f"{_short(text)} is an underscored number (YAML 1.1 only): write it without underscores"
    elif digits[:2].lower() == "0b":
        reason = f"{_short(text)} is a YAML 1.1 binary number: write it in decimal"
    elif len(digits) > 1 and digits[0] == "0" and digits.isdigit():
        reason = (f"{_short(text)} has a leading zero (YAML 1.1 reads it as an octal number, YAML 1.2 as "
                  f"decimal): write it without the zero")
    else:
        return
    raise _Refused(None, None, reason, node.start_mark)


def _short(x: Any) -> str:
    s = repr(x)
    return s if len(s) <= 40 else s[:37] + "..."


_Loader.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, list("-+0123456789."))
_Loader.add_constructor("tag:yaml.org,2002:map", _Loader.construct_yaml_map)
_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_constructor(_FLOAT_TAG, _Loader.construct_yaml_float)


# --- the fast path for long number lists ---------------------------------------------------------------

# A line "key: [n, n, ...]" (the key possibly after "- ", quoted or not) made of digits, signs, dots,
# exponents and commas only; items that are not plain decimal numbers (a leading zero, a signed ".5", which
# the YAML parser reads as text, an empty item) leave the line to the YAML parser and its checks.
_LIST_LINE = re.compile(r"^([ ]*(?:- )*(?:[A-Za-z0-9_.\-]+|\"[A-Za-z0-9_.\-]+\"|'[A-Za-z0-9_.\-]+'):[ ]+)"
                        r"\[([-+0-9.eE, ]{256,})\][ ]*$", re.MULTILINE)


_NOT_PLAIN = re.compile(r",[-+]?(?:0[0-9]|\.)")


def _number_list(body: str) -> list[Any] | None:
    """The numbers of a flow list's ``body`` (the text between the brackets) as the YAML parser reads them,
    or None when some item is not a plain decimal number (the parser then reads the line itself)."""
    # Text for YAML (a space inside an item), a YAML 1.1 octal ("017") or a signed ".5": the slow path.
    b = body.strip()
    if "  " in b:
        return None
    b = b.replace(", ", ",").replace(" ,", ",")
    if " " in b:
        return None
    joined = "," + (b[:-1] if b.endswith(",") and len(b) > 1 else b)  # a trailing comma is allowed
    if _NOT_PLAIN.search(joined):
        return None
    tokens = joined[1:].split(",")
    if not any(c in joined for c in ".eE"):
        if any(len(t.lstrip("+-")) > 18 for t in tokens):
            return None  # beyond int64: the parser names it
        try:
            return list(map(int, tokens))
        except ValueError:
            return None
    try:
        values: list[Any] = list(map(float, tokens))
    except ValueError:
        return None
    arr = np.array(values, dtype=np.float64)
    # "0" among floats is still the int 0: only whole values can be such tokens.
    for i in np.flatnonzero(arr == np.trunc(arr)).tolist():
        t = tokens[i]
        if not any(c in t for c in ".eE"):
            if len(t.lstrip("+-")) > 18:
                return None
            values[i] = int(t)
    return values


class _Lists:
    """The number lists :func:`_fast_lists` took out of a text: placeholder -> (values, original text)."""

    def __init__(self) -> None:
        self.nonce = os.urandom(6).hex()
        self.values: dict[str, list[Any]] = {}
        self.text: dict[str, str] = {}

    def restore(self, doc: Any) -> Any:
        """The parsed document with every placeholder replaced by its list (iteratively: documents may nest
        deeply), and the original text put back should a placeholder end up inside a string (a block scalar
        that happened to hold such a line)."""
        if not self.values:
            return doc
        mark = f"\ue000mien-{self.nonce}-"

        def fix(x: Any) -> Any:
            if not isinstance(x, str) or mark not in x:
                return x
            if x in self.values:
                return self.values[x]
            for k, original in self.text.items():
                x = x.replace(f"'{k}'", original)
            return x

        root = [doc]
        stack: list[Any] = [root]
        while stack:
            c = stack.pop()
            items = c.items() if isinstance(c, dict) else enumerate(c)
            for k, v in list(items):
                if isinstance(v, str):
                    c[k] = fix(v)
                elif isinstance(v, (dict, list)):
                    stack.append(v)
        return root[0]


def _fast_lists(text: str) -> tuple[str, _Lists]:
    """``text`` with each long number list replaced by a quoted placeholder, and the lists taken out.

    The placeholder holds a private-use character and a per-call nonce, so it cannot be text a user wrote.
    Each list holds what the YAML parser would make of it: ints for the integer tokens, floats otherwise.
    """
    lists = _Lists()
    if len(text) < 4096:
        return text, lists

    def sub(m: re.Match[str]) -> str:
        values = _number_list(m.group(2))
        if values is None:
            return m.group(0)
        key = f"\ue000mien-{lists.nonce}-{len(lists.values)}"
        lists.values[key] = values
        lists.text[key] = m.group(0)[len(m.group(1)):].rstrip(" ")
        return f"{m.group(1)}'{key}'"

    return _LIST_LINE.sub(sub, text), lists


# --- writing ------------------------------------------------------------------------------------------

def _umask() -> int:
    """The process umask (read without changing it where /proc allows; it is process-wide state)."""
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode_for(path: str | os.PathLike[str]) -> int:
    """The permissions a file written over ``path`` should get: the old file's, or 0666 less the umask for a
    new one (what ``open()`` gives; ``mkstemp`` alone would leave 0600, unreadable to the user's group)."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _why(e: OSError) -> str:
    return e.strerror or str(e) or e.__class__.__name__


# Linux's limits (NAME_MAX, PATH_MAX): a longer name makes every file call fail with ENAMETOOLONG.
NAME_MAX = 255
PATH_MAX = 4095


def check_file_name(path: str | os.PathLike[str], error: type[MienError] | None = None) -> None:
    """One line, before any file call, when ``path`` cannot name a file: a name (a part between slashes)
    longer than 255 bytes, a path longer than 4095, or a NUL character. ``error`` is the class raised
    (:class:`FileFormatError` for inputs, the default, or :class:`OutputError` for outputs)."""
    text = os.fspath(path)
    data = os.fsencode(text)
    reason = ""
    if b"\x00" in data:
        reason = "the file name contains a NUL character"
    elif len(data) > PATH_MAX:
        reason = f"the path is {len(data)} bytes long (at most {PATH_MAX})"
    else:
        longest = max(data.split(b"/"), key=len)
        if len(longest) > NAME_MAX:
            reason = f"a file name of {len(longest)} bytes (at most {NAME_MAX} between slashes)"
    if not reason:
        return
    shown = text if len(text) <= 60 else text[:40] + "..." + text[-12:]
    if error is OutputError:
        raise OutputError(shown, reason)
    raise FileFormatError(shown, "", reason)


def check_regular_output(p: Path) -> None:
    """An existing output that is not a regular file (a device such as /dev/full, a FIFO, a socket) is
    refused: a save replaces the file at the path, and must never replace one of those."""
    try:
        st = os.stat(p)
    except OSError:
        return
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise OutputError(p, "exists and is not a regular file (a device, FIFO or socket); Mien writes only "
                          "regular files")


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Fail early, in one line, when a file cannot be written at ``path``; return it as a Path.

    For command lines, before any long computation: the folder must exist (a typo does not create a tree of
    folders), must be a folder, and must take a new file; ``path`` itself must not be a folder. Raises
    :class:`OutputError`; writes nothing that stays.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError("''", "the output path is empty")
    check_file_name(text, OutputError)
    p = Path(text)
    if p.is_dir() or str(text).endswith(("/", os.sep)):
        raise OutputError(p, "is a folder; give a file name")
    check_regular_output(p)
    parent = p.parent
    if not parent.exists():
        raise OutputError(p, f"folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise OutputError(p, f"{str(parent)!r} is not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=parent)
    except OSError as e:
        raise OutputError(p, f"cannot create files in folder {str(parent)!r} ({_why(e)})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return p


def check_output_folder(path: str | os.PathLike[str]) -> Path:
    """Fail early, in one line, when files cannot be written into the folder ``path``; return it as a Path.

    The folder may not exist yet (it is made, with its parents, by the first save); then the nearest folder
    that does exist must take new files. Raises :class:`OutputError`; creates nothing.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError("''", "the output folder is empty")
    check_file_name(text, OutputError)
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise OutputError(p, "exists and is not a folder")
    base = p
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if base.exists() and not base.is_dir():
        raise OutputError(p, f"{str(base)!r} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".mien.", suffix=".probe", dir=base)
    except OSError as e:
        raise OutputError(p, f"cannot create files in folder {str(base)!r} ({_why(e)})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return p


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same folder, fsync, rename over the target.

    A crash at any point leaves either the old file or the new one, never a half-written file. The new file
    gets the old one's permissions (or the usual ones for a new file: 0666 less the umask). Missing parent
    folders are created. Every failure is one :class:`OutputError` line, and the old file survives it.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError("''", "the output path is empty")
    check_file_name(text, OutputError)
    p = Path(text)
    if p.is_dir():
        raise OutputError(p, "is a folder; give a file name")
    check_regular_output(p)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(p, f"cannot create folder {str(p.parent)!r} ({_why(e)})") from None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as e:
        raise OutputError(p, f"cannot create files in folder {str(p.parent)!r} ({_why(e)})") from None
    try:
        mode = file_mode_for(p)
        with os.fdopen(fd, "wb") as f:
            with contextlib.suppress(OSError):  # a file system without modes (FAT) is fine
                os.fchmod(f.fileno(), mode)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            kept = " (the old file is unchanged)" if p.exists() else ""
            reason = "is a folder; give a file name" if e.errno in (errno.EISDIR, errno.EBUSY) else (
                f"cannot write ({_why(e)}){kept}")
            raise OutputError(p, reason) from None
        raise


class OutputSet:
    """Several files written into one folder as one transaction: every target is checked first, the files
    are written into a temporary folder inside ``folder`` and moved into place only when all are written.

    A failure before the move (a bad target, a full disk, an error while making a file) leaves ``folder``
    as it was; renames need no space, so the move itself does not fail for a full disk. Each moved file
    keeps the permissions of the file it replaces::

        with OutputSet(out, ["a.yaml", "b.yaml"]) as files:
            save_unit(a, files.path("a.yaml"))
            save_unit(b, files.path("b.yaml"))

    Parameters
    ----------
    folder : the output folder (made, with its parents, when it does not exist)
    names : the file names to be written into it, all different; only these may be written
    """

    def __init__(self, folder: str | os.PathLike[str], names: list[str]) -> None:
        self.folder = check_output_folder(folder)
        seen: set[str] = set()
        for name in names:
            if not name or "/" in name or name in (".", ".."):
                raise OutputError(self.folder / name, "not a plain file name")
            if name in seen:
                raise OutputError(self.folder / name, "would be written twice (two outputs of the same name)")
            seen.add(name)
            target = self.folder / name
            check_file_name(target, OutputError)
            if target.is_dir():
                raise OutputError(target, "is a folder; give a file name")
            check_regular_output(target)
        self.names = list(names)
        self._tmp: Path | None = None
        self._made: list[Path] = []

    def __enter__(self) -> OutputSet:
        missing = []
        base = self.folder
        while not base.exists():
            missing.append(base)
            base = base.parent
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._made = missing
            self._tmp = Path(tempfile.mkdtemp(prefix=".mien.", suffix=".tmp", dir=self.folder))
        except OSError as e:
            self._cleanup()
            raise OutputError(self.folder, f"cannot create files in this folder ({_why(e)})") from None
        return self

    def path(self, name: str) -> Path:
        """Where to write ``name`` now (inside the temporary folder)."""
        assert self._tmp is not None, "use OutputSet in a with block"
        if name not in self.names:
            raise AssertionError(f"{name!r} is not one of the outputs declared")
        return self._tmp / name

    def __exit__(self, kind: object, exc: object, tb: object) -> None:
        if exc is not None:
            self._cleanup()
            return
        assert self._tmp is not None
        missing = [n for n in self.names if not (self._tmp / n).is_file()]
        assert not missing, f"outputs never written: {missing}"
        try:
            for name in self.names:
                target = self.folder / name
                with contextlib.suppress(OSError):
                    os.chmod(self._tmp / name, file_mode_for(target))
                os.replace(self._tmp / name, target)
        except OSError as e:
            self._cleanup()
            raise OutputError(self.folder / name, f"cannot move into place ({_why(e)})") from None
        self._made = []
        self._cleanup()

    def _cleanup(self) -> None:
        import shutil

        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None
        for folder in self._made:  # folders this transaction made, innermost first
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._made = []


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
# The dumper must quote strings such as "1e5" that the loader now reads as floats, or they would come
# back as numbers.
_FlowListDumper.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, list("-+0123456789."))


# --- reading ------------------------------------------------------------------------------------------

_DECIMAL = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
_NON_FINITE = ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity")


def parse_decimal(text: str) -> float:
    """A number in a text file (CSV, FAP): plain decimal notation only (``-1.5``, ``2e-3``; ``nan`` and
    ``inf`` are read so that the caller can say they are not finite). ``ValueError`` with the reason
    otherwise: Python's ``float()`` alone would read ``0_4`` as 4, the YAML 1.1 underscore rule."""
    t = text.strip()
    if _DECIMAL.fullmatch(t) or t.lower() in _NON_FINITE:
        return float(t)
    if "_" in t and _DECIMAL.fullmatch(t.replace("_", "")):
        raise ValueError(f"{t[:30]!r} is an underscored number: write it without underscores")
    raise ValueError(f"{t[:30]!r} is not a number")


def decode_text(text: str | bytes | bytearray, path: object, what: str = "YAML text") -> str:
    """The text of a file Mien reads as text (YAML, FAP, CSV): UTF-8 with or without a BOM, or UTF-16 with
    a BOM. Undecodable bytes or a NUL character are one :class:`FileFormatError` naming the byte or line."""
    if isinstance(text, (bytes, bytearray)):
        data = bytes(text)
        codec = "utf-16" if data.startswith((b"\xff\xfe", b"\xfe\xff")) else "utf-8-sig"
        try:
            text = data.decode(codec)
        except UnicodeDecodeError as e:
            other = _other_kind(path) if what == "YAML text" else ""
            if other:
                raise FileFormatError(path, "", f"{other}, not a Mien YAML file") from None
            raise FileFormatError(path, f"byte {e.start}",
                                  "not UTF-8 text (a binary file, or another encoding?)") from None
    nul = text.find("\x00")
    if nul >= 0:
        raise FileFormatError(path, f"line {text.count(chr(10), 0, nul) + 1}",
                              f"contains a NUL byte (a binary file, not {what})")
    return text


# Files users hand to a command that wants Mien YAML: what they are and where they go instead.
_OTHER_FILES: dict[str, str] = {
    **{ext: "a mesh file (rig it first: mien rig MESH --landmarks LANDMARKS.yaml -o FACE.yaml)"
       for ext in (".obj", ".ply", ".stl", ".off", ".glb")},
    ".gltf": "a glTF file (Mien exports these; it reads meshes with mien rig)",
    ".fap": "an MPEG-4 FAP file (read it with mien import FILE.fap -o UNIT.yaml)",
    ".csv": "a CSV file (read a motion CSV with mien import FILE.csv -o UNIT.yaml)",
    **{ext: "a picture or movie" for ext in (".png", ".gif", ".mp4", ".jpg", ".jpeg")},
}


def _other_kind(path: object) -> str:
    """"this is a mesh file (...)" when ``path``'s extension says it is not Mien YAML, else ""."""
    ext = os.path.splitext(str(path))[1].lower()
    return f"this is {_OTHER_FILES[ext]}" if ext in _OTHER_FILES else ""


def not_a_mapping(doc: Any, path: object, expected: str) -> FileFormatError:
    """The error for a document that parsed but is not a mapping: empty, a list, a bare word (which is
    what a FAP, CSV or OBJ file reads as); ``expected`` is what should be there, e.g. ``"schema: mien/unit@1"``.
    """
    other = _other_kind(path)
    if doc is None:
        return FileFormatError(path, "", f"the file is empty (expected a YAML mapping with '{expected}')")
    if other:
        return FileFormatError(path, "", f"{other}, not a Mien YAML file")
    got = {list: "a list", str: "a line of text", int: "a number", float: "a number", bool: "a yes/no"}.get(
        type(doc), type(doc).__name__)
    return FileFormatError(path, "", f"expected a mapping with '{expected}', got {got}")


def load_yaml_text(text: str | bytes, path: object = "<string>") -> Any:
    """Parse YAML safely; a syntax error becomes one :class:`FileFormatError` line with the line number."""
    text = decode_text(text, path)
    text, lists = _fast_lists(text)
    try:
        return lists.restore(yaml.load(text, Loader=_Loader))
    except _Refused as e:
        mark = e.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise FileFormatError(path, where, str(e.problem)) from None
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
    """The file's bytes; a missing file, a folder, a device or a file too large is one
    :class:`FileFormatError` line."""
    p = Path(path)
    if not os.fspath(path):
        raise FileFormatError("''", "", "the file name is empty")
    check_file_name(path)
    try:
        st = p.stat()
        if stat.S_ISDIR(st.st_mode):
            raise FileFormatError(p, "", "is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise FileFormatError(p, "", "is not a regular file (a device or a pipe?)")
        if st.st_size > MAX_FILE_BYTES:
            raise FileFormatError(p, "", f"is {st.st_size / 2**30:.1f} GiB, too large for a Mien file")
        return p.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(p, "", "no such file") from None
    except IsADirectoryError:
        raise FileFormatError(p, "", "is a folder, not a file") from None
    except NotADirectoryError:
        raise FileFormatError(p, "", "no such file (a part of the path is not a folder)") from None
    except OSError as e:
        raise FileFormatError(p, "", f"cannot read ({_why(e)})") from None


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
        raise not_a_mapping(doc, path, f"schema: mien/{kind}@1")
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
