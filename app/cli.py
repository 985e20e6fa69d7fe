"""The ``mien`` command line: subcommands discovered from :mod:`app.commands`.

Errors a user can cause (:class:`facecore.MienError`, bad arguments) print one line and exit 2; nothing
a user types produces a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from facecore import MienError, __version__


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad command line in one line (exit 2) instead of usage plus error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        # The user's text may hold a line break (an argument "1\n2"): shown escaped, as in every MienError.
        self.exit(2, str(MienError(f"{self.prog}: error: {message} (see '{self.prog} --help')")) + "\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mien", description="Mien: muscle-based facial animation studio and tools.")
    parser.add_argument("--version", action="version", version=f"mien {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    import app.commands as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"app.commands.{info.name}")
        mod.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args_list = list(sys.argv[1:] if argv is None else argv)
    if not args_list:
        # `mien` alone opens the studio when it exists; otherwise it lists the commands.
        choices = parser._subparsers._group_actions[0].choices if parser._subparsers else {}  # type: ignore[union-attr]
        if "studio" in choices:
            args_list = ["studio"]
        else:
            parser.print_help()
            return 0
    try:
        args = parser.parse_args(args_list)
    except SystemExit as e:  # argparse has said its one line (a bad option value) or printed --help
        return e.code if isinstance(e.code, int) else 2
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except MienError as e:
        print(f"mien: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except OSError as e:
        # The last guard: a file call no check foresaw (a name the OS refuses, a race with another
        # program) is still one line naming the file, not a traceback.
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"mien: {where}{e.strerror or e.__class__.__name__}".splitlines()[0][:400], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mien: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
