"""``spectracad gui [FILE]``: the desktop application."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("gui", help="start the desktop application", description=__doc__)
    p.add_argument("file", nargs="?", help="CAD file to open (default: the demo scene)")
    p.add_argument("--measure", action="store_true",
                   help="only the Measurement tab, in a window of its own (rig operators)")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.measure:
        from app.qt.qt_measurement_dock import run_standalone

        return run_standalone()
    from app.qt.application import run_application

    return run_application(args.file)
