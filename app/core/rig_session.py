"""The Measurement tab's rig operations, Qt-free: connect, status, home, jog, filter, snap,
plans and acquisitions. Every method blocks (serial exchanges, stage moves), so the GUI
calls them from its one device worker thread (:mod:`app.qt.qt_rig_worker`); the widgets
only show what comes back.

The simulated rig is :class:`rig.sim.rig.SimRig` (simulators behind ptys, the real
drivers through pyserial); a real rig is opened from its ports (or ``rig.toml``) with
:func:`rig.config.open_devices`. Acquisitions are :class:`rig.runner.Runner` threads; the
material is written by :func:`rig.reduce.reduce_run`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.core.rig_state import (
    PORT_DEVICES,
    ConnectSpec,
    Coverage,
    DeviceStatus,
    PlanModel,
    Snapshot,
)
from rig.config import STAGE_AXES, RigConfig, StageConfig, load_config
from rig.errors import OperatorError, RigError
from rig.kinematics import AXES
from rig.plan import HDRPolicy, Plan
from rig.runner import FINAL_STATES, RunState

#: axis -> (controller, controller axis number)
AXIS_CONTROLLER = {axis: (ctrl, i + 1) for ctrl, axes in STAGE_AXES.items()
                   for i, axis in enumerate(axes)}
#: seconds a pause on close waits for the step in progress to be committed before aborting it
PAUSE_WAIT_S = 300.0
#: seconds between two coverage reads of the journal during a long run
COVERAGE_INTERVAL_S = 1.0


def build_plan(model: PlanModel, config: RigConfig, n_bands: int) -> tuple[Plan, object]:
    """The ordered plan the editor's values describe and its estimated duration."""
    from rig.ordering import estimate_duration, order_plan
    from rig.plan import build_plan as _build
    from rig.plan import make_grid, parse_bands

    if not 0 < model.step_deg <= 90:
        raise RigError(f"angular step must be in (0, 90]°, got {model.step_deg}")
    if not 0 <= model.theta_min_deg <= model.theta_max_deg < 90:
        raise RigError(f"θ range must satisfy 0 <= min <= max < 90°, got "
                       f"{model.theta_min_deg}..{model.theta_max_deg}")
    thetas = np.arange(model.theta_min_deg, model.theta_max_deg + 1e-9, model.step_deg)
    grid = make_grid(model.step_deg, theta_nodes_deg=thetas, isotropic=model.isotropic)
    try:
        bands = parse_bands(model.bands.strip() or "all", n_bands)
    except ValueError as exc:
        raise RigError(str(exc)) from exc
    hdr = dataclasses.replace(config.hdr, start_s=model.hdr_start_s, factor=model.hdr_factor,
                              max_frames=model.hdr_max_frames)
    # an isotropic grid has no azimuth to mirror: the symmetry choice waits for a 4-D grid
    symmetry = "none" if model.isotropic else model.symmetry
    plan = _build(grid, bands, geometry=config.geometry, reciprocal=model.reciprocal,
                  hdr=HDRPolicy(**dataclasses.asdict(hdr)), white_every=model.white_every,
                  symmetry=symmetry)
    plan = order_plan(plan, config.timing)
    return plan, estimate_duration(plan, config.timing)


def describe(plan: Plan, duration) -> str:
    """One line for the plan editor: size (the samples the run counts, white reference
    included) and estimated duration."""
    checks = len(getattr(plan, "checks", ()))
    mirrored = (f" ({plan.symmetry}: {checks} of the poses verify the mirror symmetry)"
                if getattr(plan, "symmetry", "none") != "none" else "")
    return (f"{plan.n_poses} poses × {len(plan.bands)} bands + {plan.n_white_samples} "
            f"white reference = {plan.n_measurements} samples, {len(plan.steps)} steps; "
            f"estimated {format_duration(duration.total_s)}{mirrored}")


def format_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


def frame_to_rgb(frame: np.ndarray, saturation_adu: int, overlay: bool = True) -> np.ndarray:
    """Display image (h, w, 3) uint8 of a raw frame: linear grey over the frame's range,
    saturated pixels red when ``overlay``."""
    f = np.asarray(frame, np.float32)
    lo, hi = float(f.min()), float(f.max())
    grey = np.zeros(f.shape, np.uint8) if hi <= lo else \
        np.clip((f - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
    rgb = np.repeat(grey[..., None], 3, axis=2)
    if overlay:
        rgb[f >= saturation_adu] = (255, 0, 0)
    return np.ascontiguousarray(rgb)


class RigSession:
    """One connection to a rig (simulated or real) and its acquisition.

    Not thread-safe by itself: the GUI serialises calls through one worker thread, and
    manual control is refused while an acquisition owns the devices.
    """

    def __init__(self):
        self.sim = None
        self.devices = None
        self.config = RigConfig()
        self.spec: ConnectSpec | None = None
        self.runner = None
        self._virtual = None

    # -- connection -------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.devices is not None

    def connect(self, spec: ConnectSpec) -> str:
        """Open the rig ``spec`` describes; returns a one-line description."""
        self.disconnect()
        if spec.mode == "simulated":
            desc = self._connect_simulated(spec)
        elif spec.mode == "ports":
            desc = self._connect_ports(spec)
        else:
            raise RigError(f"connection mode must be 'simulated' or 'ports', got {spec.mode!r}")
        self.spec = spec
        return desc

    def _connect_simulated(self, spec: ConnectSpec) -> str:
        from rig.sim.rig import SimRig
        from rig.sim.samples import sample_from_spec

        self.config = RigConfig()
        self._virtual = sample_from_spec(spec.sample)
        accel = math.inf if spec.acceleration <= 0 else spec.acceleration
        sim = SimRig(self._virtual, acceleration=accel, faults=dict(spec.faults), seed=spec.seed,
                     timing=self.config.timing,
                     camera_kwargs={"sensor_shape": tuple(spec.sensor_shape)}).start()
        try:
            self.devices = sim.connect(timeout=spec.timeout_s)
        except BaseException:
            sim.stop()
            raise
        self.sim = sim
        return f"simulated rig: {spec.sample}, ×{accel:g} time"

    def _connect_ports(self, spec: ConnectSpec) -> str:
        from rig.config import open_devices

        config = load_config(spec.config_file) if spec.config_file else RigConfig(name="rig")
        ports = {k: v for k, v in spec.ports.items() if v}
        stages = {k: StageConfig(ports.get(k, s.port), s.pulses_per_degree)
                  for k, s in config.stages.items()}
        self.config = dataclasses.replace(
            config, stages=stages, filter_port=ports.get("filters", config.filter_port),
            camera_backend=spec.camera_backend or config.camera_backend)
        chosen = {**{k: s.port for k, s in stages.items()}, "filters": self.config.filter_port}
        missing = [label for key, label in PORT_DEVICES.items() if not chosen.get(key)]
        if missing:
            raise OperatorError(f"No serial port chosen for {', '.join(missing)}. Choose the port "
                                "of each under Serial ports, or a rig.toml in Config.")
        self.devices = open_devices(self.config)
        return f"{self.config.name}: " + ", ".join(f"{k} {v}" for k, v in ports.items())

    def disconnect(self) -> None:
        """Stop any acquisition (its journal keeps what was measured) and close the ports."""
        if self.runner is not None:
            self.runner.abort()
            self.runner.join(30.0)
            self.runner.journal.close()
            self.runner = None
        if self.devices is not None:
            self.devices.close()
            self.devices = None
        if self.sim is not None:
            self.sim.stop()
            self.sim = None

    def _require(self):
        if self.devices is None:
            raise RigError("not connected to a rig")
        if self.running:
            raise RigError("an acquisition is running: pause or abort it first")
        return self.devices

    # -- manual control ---------------------------------------------------------------------
    def status(self) -> DeviceStatus:
        dev = self._require()
        positions, busy, limits = {}, False, []
        for ctrl, axes in STAGE_AXES.items():
            st = getattr(dev, f"{ctrl}_stage").status()
            positions.update(zip(axes, st.positions_deg, strict=True))
            busy |= st.busy
            limits += [a for a, hit in zip(axes, st.limits, strict=True) if hit]
        return DeviceStatus({a: positions[a] for a in AXES}, dev.filters.position(), busy,
                            tuple(limits))

    def home(self) -> DeviceStatus:
        dev = self._require()
        for ctrl in STAGE_AXES:
            getattr(dev, f"{ctrl}_stage").home()
        return self.status()

    def jog(self, axis: str, delta_deg: float) -> DeviceStatus:
        """Relative move of one axis (degrees), confirmed with ``Q:``."""
        if axis not in AXIS_CONTROLLER:
            raise RigError(f"axis must be one of {AXES}, got {axis!r}")
        ctrl, number = AXIS_CONTROLLER[axis]
        getattr(self._require(), f"{ctrl}_stage").move_relative_deg(number, delta_deg).wait()
        return self.status()

    def set_filter(self, slot: int) -> DeviceStatus:
        self._require().filters.set_position(int(slot))
        return self.status()

    def snap(self, exposure_s: float) -> Snapshot:
        cam = self._require().camera
        cam.exposure_s = float(exposure_s)
        frame, meta = cam.acquire()
        return Snapshot(np.asarray(frame), dict(meta), int(meta.get("saturation_adu", 4095)))

    # -- acquisition ------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self.runner is not None and self.runner.state not in FINAL_STATES

    def start_run(self, plan: Plan, run_dir, *, on_progress: Callable,
                  select_target: Callable[[str], None] | None = None, meta: dict | None = None,
                  resume: bool = False):
        """Start ``plan`` in a runner thread; ``resume`` continues the journal of ``run_dir``
        (a new run refuses a directory that already holds one).

        ``on_progress(progress, coverage, status)`` is called from the runner thread after
        every step: :class:`rig.runner.Progress`, a :class:`Coverage` (or None between two
        reads) and the :class:`DeviceStatus` of the last committed step (None before it).
        """
        from rig.journal import JOURNAL_NAME
        from rig.runner import Runner

        dev = self._require()
        writable_dir(run_dir)
        if not resume and (Path(run_dir) / JOURNAL_NAME).exists():
            refuse_started_run(run_dir)
        world = self.sim.world if self.sim is not None else None
        if world is not None:
            select_target = self._sim_target(world)
        info = {"sample": self.spec.sample if self.spec else "", **(meta or {})}
        if world is not None:
            b = world.bands
            info["bands"] = {"H": np.asarray(b.H).tolist(),
                             "wavelengths": np.asarray(b.wavelengths).tolist(),
                             "centers_nm": np.asarray(b.centers_nm).tolist()}
        last = [0.0]

        def progress(p) -> None:
            now = time.monotonic()
            cov = None
            if p.state != RunState.RUNNING or now - last[0] >= COVERAGE_INTERVAL_S or \
                    p.steps_done == p.steps_total:
                last[0] = now
                cov = coverage(self.runner.journal, plan) if self.runner is not None else None
            status = run_status(self.runner.journal) if self.runner is not None else None
            on_progress(p, cov, status)

        self.runner = Runner(plan, dev, run_dir, config=self.config, seed=self.spec.seed
                             if world is not None else None,
                             hooks=self.sim.run_hooks() if world is not None else None,
                             select_target=select_target, on_progress=progress, meta=info)
        return self.runner.start()

    def _sim_target(self, world):
        from rig.sim.samples import spectralon

        white, sample = spectralon(), self._virtual

        def select(name: str) -> None:
            world.sample = white if name == "white" else sample
        return select

    def pause_run(self, timeout_s: float = PAUSE_WAIT_S) -> RunState | None:
        """Pause the acquisition and wait (at most ``timeout_s``) until the step in progress
        is committed: the journal then continues with nothing lost. Returns the state."""
        runner = self.runner
        if runner is None:
            return None
        runner.pause()
        deadline = time.monotonic() + timeout_s
        while runner.state == RunState.RUNNING and time.monotonic() < deadline:
            runner.join(0.02)                  # returns early once the runner has finished
        return runner.state

    def finish_run(self, out) -> str:
        """Wait for the runner, close its journal and write the material file ``out``."""
        from rig.reduce import reduce_run

        runner, self.runner = self.runner, None
        if runner is None:
            raise RigError("no acquisition to finish")
        runner.join()
        runner.journal.close()
        if runner.state != RunState.DONE:
            raise RigError(f"acquisition {runner.state}: {runner.fault or runner.error}")
        material = reduce_run(runner.journal.run_dir, name=Path(out).stem)
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        material.save(out)
        return str(out)

    def release_run(self) -> tuple[str, BaseException | None]:
        """Forget a stopped (aborted, failed) runner: its run directory and its error."""
        runner, self.runner = self.runner, None
        if runner is None:
            return "", None
        runner.join()
        runner.journal.close()
        return str(runner.journal.run_dir), runner.error


def refuse_started_run(run_dir) -> None:
    """A new run in ``run_dir``: refused if it holds measured steps; a run that stopped
    before its first step (nothing measured, :mod:`rig.rundir`) is cleared instead."""
    from rig.rundir import RunLock, clear_unstarted, run_state

    with RunLock(run_dir):
        if run_state(run_dir)[1]:
            raise RigError(f"{run_dir} already holds a run: continue it, or choose another "
                           "output file")
        clear_unstarted(run_dir)


def writable_dir(run_dir) -> None:
    """Create the run directory ``run_dir`` (``<material file>.run``) or raise an
    :class:`rig.errors.OperatorError` that names the material file and what to do."""
    out = str(run_dir).removesuffix(".run")
    try:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
        probe = Path(run_dir) / ".write-test"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OperatorError(f"The material file '{out}' cannot be written here ({reason.lower()} "
                            f"for '{exc.filename or run_dir}'). Choose another material file, "
                            "or leave the field empty for an automatic name.") from exc


def journal_plan(run_dir) -> Plan:
    """The plan a run directory's journal was started with."""
    from rig.journal import Journal, find_journal

    with Journal(find_journal(run_dir)) as j:
        return Plan.from_dict(j.meta("plan"))


def run_status(journal) -> DeviceStatus | None:
    """Stage positions and filter slot at the end of the journal's last committed step."""
    state = journal.last_state()
    if state is None or "stage" not in state:
        return None
    stage = state["stage"]
    return DeviceStatus({a: float(stage[a]) for a in AXES if a in stage},
                        int(state.get("filter", 0)))


def coverage(journal, plan: Plan) -> Coverage:
    """Measured poses of ``plan`` and their mean band signal, from the journal."""
    sums: dict[int, list[float]] = {}
    for s in journal.samples():
        if s.pose >= 0:
            sums.setdefault(s.pose, []).append(s.signal)
    poses = np.array(sorted(sums), int)
    signal = np.array([np.mean(sums[p]) for p in poses], float)
    return Coverage(np.asarray(plan.angles, float), poses, signal)
