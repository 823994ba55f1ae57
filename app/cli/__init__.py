"""The ``spectracad`` command line.

Each subcommand lives in its own module of :mod:`app.cli.commands` and exposes
``register(subparsers)``; modules are discovered, so adding a command touches one file.
Errors that users can act on (bad files, bad options) print one line and exit 2;
they never show a traceback (``--debug`` does).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
import warnings

import app.cli.commands

EXIT_USER_ERROR = 2


class OneLineParser(argparse.ArgumentParser):
    """A parser whose usage errors are one line and exit 2, like every other user error.

    argparse prints the whole usage first; for a subcommand with thirty options that hides
    the one line that matters. ``spectracad COMMAND --help`` still shows the usage.
    Subparsers inherit the class (``add_subparsers`` uses the parent's class).
    """

    def error(self, message: str):
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="spectracad",
        description="Multispectral rendering of CAD parts in measured materials.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(app.cli.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"app.cli.commands.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def _user_errors() -> tuple[type[BaseException], ...]:
    from cad.errors import CADError
    from rig.errors import RigError
    from spectral.core.errors import SpectralError

    return (CADError, SpectralError, RigError, FileNotFoundError, ValueError, OSError)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        with warnings.catch_warnings():
            # every warning is shown once, as one line, whatever filters the caller set
            warnings.simplefilter("always")
            # an unclosed file is a developer's diagnostic, emitted whenever the collector
            # runs (even for a file of another caller in this process): not the user's warning
            warnings.simplefilter("ignore", ResourceWarning)
            if not args.debug:
                warnings.showwarning = _show_warning
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR


if __name__ == "__main__":
    sys.exit(main())
