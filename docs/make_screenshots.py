"""Write docs/screenshots/*.png: what a new user sees first (``make screenshots``, under Xvfb).

The main window on the demo scene under D65 and under illuminant A, the spectral
panel, the pixel probe and the display gamut view, the Lights dock with a rect and a sphere
light, the booth, the studio environment and compare mode, at the default window size
(1280 × 800).
``python docs/make_screenshots.py NAME ...`` makes only the shots named (:data:`SHOTS`:
``lights``, ``environment``, ``compare``, ``library``, ``sizes`` (the window at 1280×800 and
1920×1080); ``--lights`` is ``lights``).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QApplication

OUT = Path(__file__).resolve().parent / "screenshots"
TIMEOUT_MS = 300_000
RELIGHT_CYCLE = ("A", "FL2", "D50", "LED-B3")
#: the shots that can be made alone (``make_screenshots.py NAME ...``)
SHOTS = ("lights", "environment", "compare", "library", "sizes")
#: passes of the environment shot: the studio's softbox in the metal ring without sample noise
ENVIRONMENT_SPP = 32


def until(predicate, timeout=TIMEOUT_MS) -> None:
    """Spin the event loop until ``predicate()`` holds (polled every 20 ms)."""
    loop, timer, waited = QEventLoop(), QTimer(interval=20), [0]

    def poll():
        waited[0] += 20
        if predicate() or waited[0] > timeout:
            loop.quit()

    timer.timeout.connect(poll)
    timer.start()
    loop.exec()
    timer.stop()


class Counts:
    """How often each signal fired (connected before the action, so nothing is missed)."""

    def __init__(self, session):
        self.frames = self.infos = self.probes = 0
        session.frame_shown.connect(self._frame)
        session.spectral_info.connect(self._info)
        session.state.probe.events.result.connect(self._probe)

    def _frame(self, request, frame):
        self.frames += request.final

    def _info(self, _info):
        self.infos += 1

    def _probe(self, _result):
        self.probes += 1

    def after(self, action, *, frames=1, infos=0, probes=0):
        """Run ``action()`` and wait for that many more full frames / spectral infos / probes."""
        target = (self.frames + frames, self.infos + infos, self.probes + probes)
        action()
        until(lambda: all(now >= goal for now, goal in
                          zip((self.frames, self.infos, self.probes), target, strict=True)))


def settle(ms: int = 400) -> None:
    loop = QEventLoop()
    QTimer.singleShot(ms, loop.quit)
    loop.exec()


def main(argv=None) -> int:
    only = {name.removeprefix("--") for name in (sys.argv[1:] if argv is None else argv)}
    if only - set(SHOTS):
        print(f"unknown shots {sorted(only - set(SHOTS))}; expected some of {', '.join(SHOTS)}")
        return 2
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from app.demo import demo_part
    from app.qt.application import make_main_window

    QApplication.instance() or QApplication(sys.argv[:1])
    OUT.mkdir(parents=True, exist_ok=True)
    ini = Path(tempfile.mkdtemp()) / "screenshots.ini"  # never the user's own settings
    w = make_main_window(settings_path=ini, dialogs=False)
    s = w.session
    s.frame_shown.connect(lambda r, f: print(f"frame {f.size} {r.settings.illuminant}: "
                                             f"{ {k: round(v) for k, v in f.timings.items()} }"))
    n = Counts(s)
    n.after(lambda: w.open_file(demo_part()), infos=1)
    settle()
    if not only:
        first_shots(w, s, n)
    if not only or "lights" in only:
        lights_shots(w, n)
    if not only:
        booth_shots(w, s, n)
    if not only or "environment" in only:
        environment_shot(w, s, n)
    if not only or "compare" in only:
        compare_shots(w)
    if not only or "library" in only:
        library_shots(w)
    if not only or "sizes" in only:
        size_shots(w)
    w.close()
    return 0


def first_shots(w, s, n) -> None:
    """The demo under D65 and A, the spectral panel, the probe, six primaries, relight latency."""
    w.grab().save(str(OUT / "main_D65.png"))
    w._docks[2].widget().grab().save(str(OUT / "spectral_panel.png"))
    n.after(lambda: setattr(s.state.spectral, "illuminant", "A"), infos=1)
    settle()
    w.grab().save(str(OUT / "main_A.png"))
    ys, xs = s.frame.hit.nonzero()
    i = len(xs) // 3
    n.after(lambda: w._probe_click(int(xs[i]), int(ys[i])), frames=0, probes=1)
    settle()
    w._docks[3].widget().grab().save(str(OUT / "probe.png"))
    n.after(lambda: setattr(s.state.spectral, "illuminant", "D65"), infos=1)
    n.after(lambda: setattr(s.state.display, "profile", "six-primary"))
    w._docks[4].raise_()
    settle(800)
    w._docks[4].widget().grab().save(str(OUT / "display_gamut.png"))
    w.grab().save(str(OUT / "main_six_primary.png"))
    n.after(lambda: setattr(s.state.display, "profile", "sRGB"))
    print(f"relight latency (illuminant change -> frame shown), {s.frame.size[0]}×{s.frame.size[1]}:")
    for name in RELIGHT_CYCLE * 3:
        settle(300)  # a user's pace: the previous change's plots are drawn
        n.after(lambda name=name: setattr(s.state.spectral, "illuminant", name), infos=1)
        print(f"  {name}: {s.last_latency_ms:.0f} ms shown; stages "
              f"{ {k: round(v, 1) for k, v in s.frame.timings.items()} }")


def lights_shots(w, n) -> None:
    """The Lights dock at 1280×800 with a rect and a sphere light added; then as before."""
    size = w.size()
    w.resize(1280, 800)
    before = w.session.state.lights.sources
    n.after(lambda: w.lights_panel.add_light("rect"))
    n.after(lambda: w.lights_panel.add_light("sphere"))
    settle()
    w.grab().save(str(OUT / "lights_main.png"))
    w.dock("Lights").widget().ensureWidgetVisible(w.lights_panel.editor(2))  # the new ones
    settle()
    w.dock("Lights").grab().save(str(OUT / "lights_dock.png"))
    n.after(lambda: setattr(w.session.state.lights, "sources", before))
    w.resize(size)


def booth_shots(w, s, n) -> None:
    """The demo in the textile booth under D65, then the TL84 tubes (a relight), 16 passes."""
    n.after(lambda: w.booth_panel.choose("textile"))
    n.after(lambda: setattr(s.state.render_quality, "spp", 16))
    settle()
    w.grab().save(str(OUT / "booth_textile_D65.png"))
    scale = {**s.state.lights.group_scale, "TL84": 1.0, "D65": 0.0}
    n.after(lambda: setattr(s.state.lights, "group_scale", scale))
    settle()
    w.grab().save(str(OUT / "booth_textile_TL84.png"))


def environment_shot(w, s, n) -> None:
    """The demo lit by the studio map beside the key light (Lights ▸ Environment), on a floor."""
    from app.core.settings import LightSpec

    if s.state.lights.sources != (LightSpec(),):
        n.after(lambda: w.booth_panel.choose(None))
    n.after(lambda: w.environment_panel.choose("studio"))
    n.after(lambda: w.floor_panel.floor.setChecked(True))
    n.after(lambda: setattr(s.state.render_quality, "spp", ENVIRONMENT_SPP))
    w.dock("Lights").raise_()
    settle()
    w.grab().save(str(OUT / "gui_environment.png"))


def compare_shots(w) -> None:
    """View ▸ Compare: the view against side B under illuminant A, split, then the ΔE00 map."""
    ctrl, panel = w.compare, w.compare_panel

    def compared(action, done=lambda cmp: True):
        action()
        until(lambda: not ctrl.model.busy and w.session.worker.busy == 0 and ctrl.comparison is not None
              and done(ctrl.comparison))
        settle()

    compared(w.compare_action.trigger)
    compared(lambda: panel.choose(panel.illuminant, "A"), lambda c: str(c.settings_b.illuminant) == "A")
    w.grab().save(str(OUT / "compare_split.png"))
    panel.choose(panel.show_combo, "dE")
    settle()
    ys, xs = ctrl.comparison.mask.nonzero()
    ctrl.probe(int(xs[len(xs) // 2]), int(ys[len(ys) // 2]))
    settle()
    w.grab().save(str(OUT / "compare_map.png"))
    w.compare_action.trigger()



def until_full_frame(w) -> None:
    """Wait for the render of the whole viewport (not its quarter-resolution preview)."""
    s = w.session
    until(lambda: s.worker.busy == 0 and s.frame is not None
          and s.frame.size[0] >= 0.9 * w.viewport.width())
    settle()


def library_shots(w) -> None:
    """The Library dock raised, every swatch rendered under the current illuminant."""
    panel, dock = w.library_panel, w.dock("Library")
    dock.raise_()
    panel.refresh()
    until(lambda: panel.list.count() > 0 and len(panel.shown) == panel.list.count())
    settle(1500)
    until_full_frame(w)
    w.grab().save(str(OUT / "library_main.png"))
    dock.grab().save(str(OUT / "library_dock.png"))
    w.dock("Lights").raise_()


def size_shots(w) -> None:
    """The main window at the two screen sizes the layout is checked at (1280×800, 1920×1080)."""
    for width, height in ((1280, 800), (1920, 1080)):
        w.showNormal()
        w.resize(width, height)
        settle(1500)
        until_full_frame(w)
        w.grab().save(str(OUT / f"main_{width}x{height}.png"))


if __name__ == "__main__":
    raise SystemExit(main())
