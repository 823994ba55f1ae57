"""``spectracad gui [FILE]``: the desktop application."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("gui", help="start the desktop application", description=__doc__)
    p.add_argument("file", nargs="?", help="CAD file to open (default: the demo scene)")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.qt.application import run_application

    return run_application(args.file)
