"""Write docs/screenshots/*.png: what a new user sees first (``make screenshots``, under Xvfb).

The main window on the demo scene under D65 and under illuminant A, the spectral
panel, the pixel probe and the display gamut view, at the default window size.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QApplication

OUT = Path(__file__).resolve().parent / "screenshots"
TIMEOUT_MS = 300_000


def wait(signal, accept=lambda *a: True, timeout=TIMEOUT_MS):
    """Spin the event loop until ``signal`` fires with arguments ``accept`` likes."""
    loop = QEventLoop()

    def check(*args):
        if accept(*args):
            loop.quit()

    signal.connect(check)
    QTimer.singleShot(timeout, loop.quit)
    loop.exec()
    signal.disconnect(check)


def full(request, frame) -> bool:
    return request.scale == 1.0


def settle(ms: int = 400) -> None:
    loop = QEventLoop()
    QTimer.singleShot(ms, loop.quit)
    loop.exec()


def main() -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from app.commands.demo import demo_part
    from app.qt.application import make_main_window

    QApplication.instance() or QApplication(sys.argv[:1])
    OUT.mkdir(parents=True, exist_ok=True)
    ini = Path(tempfile.mkdtemp()) / "screenshots.ini"  # never the user's own settings
    w = make_main_window(settings_path=ini, dialogs=False)
    s = w.session
    s.frame_shown.connect(lambda r, f: print(f"frame {f.size} {r.settings.illuminant}: "
                                             f"{ {k: round(v) for k, v in f.timings.items()} }"))
    w.open_file(demo_part())
    wait(s.frame_shown, full)
    wait(s.spectral_info)
    settle()
    w.grab().save(str(OUT / "main_D65.png"))
    w._docks[2].widget().grab().save(str(OUT / "spectral_panel.png"))
    s.state.spectral.illuminant = "A"
    wait(s.frame_shown, full)
    wait(s.spectral_info)
    settle()
    w.grab().save(str(OUT / "main_A.png"))
    ys, xs = s.frame.hit.nonzero()
    i = len(xs) // 3
    w._probe_click(int(xs[i]), int(ys[i]))
    wait(s.state.probe.events.result)
    settle()
    w._docks[3].widget().grab().save(str(OUT / "probe.png"))
    s.state.spectral.illuminant = "D65"
    s.state.display.profile = "six-primary"
    wait(s.frame_shown, full)
    w._docks[4].raise_()
    settle(800)
    w._docks[4].widget().grab().save(str(OUT / "display_gamut.png"))
    w.grab().save(str(OUT / "main_six_primary.png"))
    print(f"relight latency (illuminant change -> frame shown): {s.last_latency_ms:.0f} ms")
    w.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
