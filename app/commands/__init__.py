"""CLI subcommands, one module each. Every module defines ``register(subparsers)``, which adds its parser and
sets ``func`` to a callable taking the parsed arguments and returning an exit code; :mod:`app.cli`
discovers the modules, so adding a command touches no shared file."""
