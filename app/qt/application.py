"""Entry points of the desktop application (``spectracad gui``, ``make gui``)."""

from __future__ import annotations

import sys

DEFAULT_SIZE = (1280, 800)
#: seconds a thread may hold the GIL before handing over (Python's default is 5 ms). The GUI
#: thread releases and re-takes the GIL at every numpy/VTK call; while the render worker runs
#: Python code each re-take could wait a full interval, which adds up to stalls of ~0.3 s.
GIL_SWITCH_INTERVAL_S = 0.0005


def make_main_window(file=None, *, settings_path=None, synchronous: bool = False,
                     dialogs: bool = True, confirm_script=None, size=DEFAULT_SIZE):
    """Build (and show) the main window; open ``file`` if given. A QApplication must exist."""
    from app.qt.qt_main_window import QtMainWindow

    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    window = QtMainWindow(settings_path=settings_path, synchronous=synchronous, dialogs=dialogs,
                          confirm_script=confirm_script)
    window.resize(*size)
    window.show()
    if file is not None:
        window.open_file(file)
    return window


def run_application(file=None) -> int:
    """Start the GUI with ``file`` (default: the bundled demo scene); returns the exit code."""
    from PySide6.QtWidgets import QApplication

    from app.demo import DEMO

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("SpectraCAD")
    window = make_main_window()
    if not window.session_files.offer_recovery():  # after a crash: the autosaved session instead
        window.open_file(file or DEMO.part)
    code = app.exec()
    del window
    return code
