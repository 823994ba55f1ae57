"""Event-loop gaps of the main window during camera changes: thread worker vs render process.

A 10 ms QTimer records its ticks while the camera is orbited programmatically (mouse drags
sent to the VTK interactor, as in tests/app/test_gui_camera_stall.py): each change is a
drag of a few mouse moves 16 ms apart, and the next change starts as soon as the
previous view's quarter pass is shown, so the full-resolution render is running under it.
Each worker (``thread``: a thread of the GUI process, ``process``: the render process) is
measured quiet and with one CPU-bound process beside it (``python -c "while True: pass"``)
on the same cores, in one run. The largest gap is what a user feels as a freeze.

    xvfb-run -a -s "-screen 0 1920x1080x24" python -m bench.gui_latency \\
        [--changes 12] [--repeat 2] [--workers thread process] [--loads quiet busy]

Writes ``bench/results/gui_latency.json`` (per case: max / p99 / median gap, the gaps over
100 ms, how much of the five worst gaps the viewport's own VTK draws took, the wall time,
``/proc/loadavg`` before and after). Not a unit test: figures depend
on the machine and on whatever else runs on it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "gui_latency.json"
TICK_MS = 10
TARGET_MS = 100
IDLE_TICKS, IDLE_GAP_MS = 5, 200
ORBIT_MOVES, ORBIT_STEP_PX, MOVE_MS = 4, 15, 16  # a drag as a 60 Hz mouse sends it
TIMEOUT_S = 600
BUSY_CODE = "while True: pass"


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def wait_until(cond, timeout_s: float = TIMEOUT_S) -> None:
    """Run the event loop until ``cond()`` (checked every 5 ms); raise on timeout."""
    from PySide6.QtCore import QEventLoop, QTimer

    if cond():
        return
    loop, deadline = QEventLoop(), time.monotonic() + timeout_s
    poll = QTimer(interval=5)

    def check():
        if cond() or time.monotonic() > deadline:
            loop.quit()

    poll.timeout.connect(check)
    poll.start()
    loop.exec()
    poll.stop()
    if not cond():
        raise TimeoutError("the window did not get there in time")


def drag(viewport, moves: list[int]) -> None:
    """One orbit: press, then a mouse move every MOVE_MS (``moves`` px each), release."""
    from PySide6.QtCore import QEvent, QPointF, Qt, QTimer
    from PySide6.QtGui import QMouseEvent
    from PySide6.QtWidgets import QApplication

    widget = viewport.plotter.interactor
    pos = [QPointF(widget.width() / 2, widget.height() / 2)]

    def send(kind, buttons):
        button = Qt.LeftButton if kind != QEvent.MouseMove else Qt.NoButton
        QApplication.sendEvent(widget, QMouseEvent(kind, pos[0], widget.mapToGlobal(pos[0]), button,
                                                   buttons, Qt.NoModifier))

    send(QEvent.MouseButtonPress, Qt.LeftButton)
    for i, dx in enumerate(moves):
        def step(dx=dx):
            pos[0] += QPointF(dx, 0)
            send(QEvent.MouseMove, Qt.LeftButton)
        QTimer.singleShot(MOVE_MS * (i + 1), step)
    QTimer.singleShot(MOVE_MS * (len(moves) + 1), lambda: send(QEvent.MouseButtonRelease, Qt.NoButton))


def vtk_draws(window) -> list[tuple[float, float]]:
    """A list that fills with (start, end) of every VTK render of the viewport (GUI thread):
    how much of a gap was the preview's own drawing (Mesa's software GL), not a wait."""
    out, start = [], []
    ren_win = window.viewport.plotter.ren_win
    ren_win.AddObserver("StartEvent", lambda *_: start.append(time.perf_counter()))
    ren_win.AddObserver("EndEvent", lambda *_: start and out.append((start.pop(), time.perf_counter())))
    return out


def overlap_ms(spans, a: float, b: float) -> float:
    """Milliseconds of ``spans`` inside the interval (a, b)."""
    return sum(max(0.0, min(e, b) - max(s, a)) for s, e in spans) * 1e3


def measure(window, changes: int) -> dict:
    """Orbit ``changes`` times under the 10 ms ticker; gap statistics in ms."""
    from PySide6.QtCore import QTimer

    session = window.session
    shown: list[tuple[int, float]] = []
    session.frame_shown.connect(lambda r, f: shown.append((r.serial, r.scale)))
    draws = vtk_draws(window)
    ticks: list[float] = []
    timer = QTimer(interval=TICK_MS)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    wait_until(lambda: session.worker.busy == 0 and len(ticks) > IDLE_TICKS
               and np.diff(ticks[-IDLE_TICKS:]).max() * 1e3 < IDLE_GAP_MS)
    first, t0 = len(ticks) - 1, time.perf_counter()
    service = session.worker.service
    for i in range(changes):
        old = service.latest_serial
        direction = 1 if i % 4 < 2 else -1  # back and forth: the part stays in view
        QTimer.singleShot(0, lambda d=direction: drag(window.viewport, [d * ORBIT_STEP_PX] * ORBIT_MOVES))
        wait_until(lambda old=old: any(s > old and sc == 0.25 for s, sc in shown))
    last = service.latest_serial
    wait_until(lambda: (last, 1.0) in shown)
    n = len(ticks)
    wait_until(lambda: len(ticks) > n + IDLE_TICKS)
    timer.stop()
    gaps = np.diff(ticks[first:]) * 1e3
    worst = np.argsort(gaps)[-5:][::-1]
    in_draws = [round(overlap_ms(draws, ticks[first + i], ticks[first + i + 1]), 1) for i in worst]
    return {"worst5_in_vtk_draws_ms": in_draws, "vtk_draws": len(draws),
            "vtk_draw_max_ms": round(max((b - a for a, b in draws), default=0.0) * 1e3, 1),
            "frames_shown": len(shown),
"changes": changes, "ticks": len(gaps), "wall_s": round(time.perf_counter() - t0, 2),
            "max_ms": round(float(gaps.max()), 1), "p99_ms": round(float(np.percentile(gaps, 99)), 1),
            "median_ms": round(float(np.median(gaps)), 1),
            "over_target": int((gaps > TARGET_MS).sum()),
            "worst5_ms": [round(float(g), 1) for g in np.sort(gaps)[-5:][::-1]]}


def open_window(app, worker: str, demo: str, tmp: Path):
    """A window at the application's default size with ``worker``, the demo part shown."""
    from app.core.render_process import ENV_SWITCH
    from app.qt.application import DEFAULT_SIZE, make_main_window

    os.environ[ENV_SWITCH] = "1" if worker == "process" else "0"
    window = make_main_window(settings_path=tmp / f"{worker}.ini", dialogs=False, size=DEFAULT_SIZE,
                              confirm_script=lambda path: False)
    assert window.session.worker.process == (worker == "process")
    shown = []
    window.session.frame_shown.connect(lambda r, f: shown.append(r.final))
    window.open_file(demo)
    wait_until(lambda: any(shown) and window.session.worker.busy == 0)
    return window


def run_case(app, worker: str, load: str, changes: int, demo: str, tmp: Path) -> dict:
    window = open_window(app, worker, demo, tmp)
    busy = None
    try:
        if load == "busy":
            busy = subprocess.Popen([sys.executable, "-c", BUSY_CODE])
            time.sleep(1.0)  # let the scheduler see it as CPU-bound
        before = loadavg()
        result = measure(window, changes)
        result.update(worker=worker, load=load, loadavg_before=before, loadavg_after=loadavg(),
                      viewport=list(window.viewport.pixel_size()))
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
        window.close()
        window.deleteLater()
        app.processEvents()
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--changes", type=int, default=12, help="camera changes per case")
    ap.add_argument("--repeat", type=int, default=2, help="rounds over every case (interleaved)")
    ap.add_argument("--workers", nargs="+", default=["thread", "process"], choices=["thread", "process"])
    ap.add_argument("--loads", nargs="+", default=["quiet", "busy"], choices=["quiet", "busy"])
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    import tempfile

    from PySide6.QtWidgets import QApplication

    from app.demo import demo_part

    app = QApplication.instance() or QApplication(sys.argv[:1])
    demo = str(demo_part())
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):
            for load in args.loads:
                for worker in args.workers:
                    res = run_case(app, worker, load, args.changes, demo, Path(tmp))
                    res["round"] = r
                    runs.append(res)
                    print(f"{worker:8s} {load:6s} max {res['max_ms']:6.1f} ms  p99 {res['p99_ms']:6.1f}  "
                          f"median {res['median_ms']:5.1f}  >{TARGET_MS} ms: {res['over_target']:3d}  "
                          f"load {res['loadavg_before']}", flush=True)
    summary = {}
    for load in args.loads:
        for worker in args.workers:
            mine = [x for x in runs if x["worker"] == worker and x["load"] == load]
            summary[f"{worker}/{load}"] = {"max_ms": [x["max_ms"] for x in mine],
                                           "p99_ms": [x["p99_ms"] for x in mine],
                                           "median_ms": [x["median_ms"] for x in mine]}
    out = {"command": "python -m bench.gui_latency " + " ".join(argv or sys.argv[1:]),
           "tick_ms": TICK_MS, "target_ms": TARGET_MS, "orbit": f"{ORBIT_MOVES} moves of {ORBIT_STEP_PX} px",
           "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                       "platform": platform.platform()},
           "summary": summary, "runs": runs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
