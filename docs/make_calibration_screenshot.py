"""Write docs/screenshots/display_calibration.png: Display ▸ Calibrate… after a calibration of
the simulated six-primary display, a re-check after 1000 h of drift and a refit (under Xvfb:
``xvfb-run -a python docs/make_calibration_screenshot.py``; a few minutes on 2 cores)."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QEventLoop
from PySide6.QtWidgets import QApplication

OUT = Path(__file__).resolve().parent / "screenshots" / "display_calibration.png"


def _run(dialog, button: str) -> None:
    """Click ``button`` and spin the event loop until its check finished (or failed)."""
    loop = QEventLoop()
    dialog.finished_check.connect(loop.quit)
    dialog.failed.connect(loop.quit)
    dialog.buttons[button].click()
    loop.exec()
    dialog.finished_check.disconnect(loop.quit)
    dialog.failed.disconnect(loop.quit)


def main() -> int:
    from app.qt.qt_display_calibration import QtDisplayCalibration
    from app.qt.qt_output_window import QtOutputWindow

    app = QApplication.instance() or QApplication([])
    out = QtOutputWindow()
    dialog = QtDisplayCalibration(lambda: out)
    dialog.show()
    for button in ("Calibrate", "Re-check", "Refit"):
        _run(dialog, button)
    app.processEvents()
    OUT.parent.mkdir(exist_ok=True)
    dialog.grab().save(str(OUT))
    print(f"wrote {OUT}")
    dialog.close()
    out.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
