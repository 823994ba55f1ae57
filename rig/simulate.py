"""A complete simulated acquisition: SimRig (simulators behind ptys, real drivers) + Runner.

The simulation entry point of the rig: the one module of ``rig`` outside ``rig/sim``
that imports the simulator (an import-linter contract holds the rest to it). It passes
the runner the simulated world's hooks (:class:`rig.sim.world.SimWorldHooks`: clock,
resume restore); the runner measures with the instrument the journal names.

Everything needed to rebuild the simulated rig is written to the journal (sample, seed,
camera size, lamp drift, clock), so :func:`resume_simulated` continues a run from its
directory alone - in a new process after a crash or ``kill -9``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from rig.config import RigConfig
from rig.errors import RigError
from rig.journal import Journal, find_journal
from rig.plan import Plan
from rig.runner import Progress, Runner
from rig.sim.faults import LampDrift
from rig.sim.rig import SimRig
from rig.sim.samples import sample_from_spec, spectralon
from rig.sim.timing import SimClock
from rig.sim.world import SimWorld, SimWorldHooks
from rig.spectroradiometer import mark_journal

#: camera of simulated runs unless told otherwise: small, so runs are fast
DEFAULT_SENSOR = (24, 24)


def _sim_spec(sample: str, seed: int, sensor_shape, lamp_drift: LampDrift | None,
              acceleration: float) -> dict:
    return {"sample": sample, "seed": seed, "sensor_shape": list(sensor_shape),
            "lamp_drift": dataclasses.asdict(lamp_drift or LampDrift()),
            "acceleration": "inf" if math.isinf(acceleration) else acceleration}


def _band_meta(world: SimWorld) -> dict:
    b = world.bands
    return {"H": np.asarray(b.H).tolist(), "wavelengths": np.asarray(b.wavelengths).tolist(),
            "centers_nm": np.asarray(b.centers_nm).tolist()}


def run_simulated(plan: Plan, run_dir, *, sample: str = "red-satin", seed: int = 0,
                  sensor_shape=DEFAULT_SENSOR, lamp_drift: LampDrift | None = None,
                  acceleration: float = math.inf, store_images: bool = False,
                  config: RigConfig | None = None, faults=None,
                  on_progress: Callable[[Progress], None] | None = None,
                  runner_hook: Callable[[Runner], None] | None = None,
                  stop_on_fault: bool = False, meta: dict | None = None) -> Runner:
    """Run (or resume, if ``run_dir`` holds a journal) ``plan`` on a fresh simulated rig.

    Returns the finished :class:`Runner` (``.state``, ``.error``, ``.journal``).
    ``runner_hook`` receives the runner before it starts (e.g. to pause or abort it);
    ``meta`` adds to the run description (output path, instrument of a new run).
    """
    spec = _sim_spec(sample, seed, sensor_shape, lamp_drift, acceleration)
    config = config or RigConfig()
    virtual = sample_from_spec(sample)
    white = spectralon()
    clock = SimClock(acceleration)
    world = SimWorld(virtual, clock=clock, timing=config.timing, lamp_drift=lamp_drift)
    with SimRig(virtual, world=world, faults=faults, seed=seed,
                pulses_per_degree=config.stages["light"].pulses_per_degree[0],
                camera_kwargs={"sensor_shape": tuple(sensor_shape)}) as rig:
        devices = rig.connect()

        def select_target(name: str) -> None:
            world.sample = white if name == "white" else virtual

        try:
            runner = Runner(plan, devices, run_dir, config=config, seed=seed,
                            hooks=SimWorldHooks(world),
                            store_images=store_images, select_target=select_target,
                            on_progress=on_progress, stop_on_fault=stop_on_fault,
                            meta={**(meta or {}), "simulation": spec, "sample": sample,
                                  "bands": _band_meta(world)})
            if runner_hook is not None:
                runner_hook(runner)
            runner.run()
            runner.journal.close()
        finally:
            devices.close()
    return runner


def run_simulated_spectro(plan: Plan, run_dir, **kwargs) -> Runner:
    """:func:`run_simulated` with the spectroradiometer (``kwargs`` alike; the plan from
    :func:`rig.spectroradiometer.spectro_plan`).

    Resume with :func:`resume_simulated`: the journal names the instrument.
    """
    mark_journal(run_dir)
    return run_simulated(plan, run_dir, **kwargs)


def resume_simulated(run_dir, *, sample: str | None = None, **kwargs) -> Runner:
    """Continue the simulated run of ``run_dir`` with the settings its journal recorded.

    ``sample`` is the virtual sample now on the rig (default: the recorded one); another
    than the journal's raises :class:`rig.errors.ResumeMismatch` (:mod:`rig.resume`).
    """
    run_dir = find_journal(run_dir)
    with Journal(run_dir) as j:
        spec, plan_d, cfg = j.meta("simulation"), j.meta("plan"), j.meta("config")
        store_images = bool(j.meta("store_images", False))
    if spec is None:
        raise RigError(f"{run_dir}: not a simulated run (no simulation settings in the journal)")
    from rig.config import config_from_dict

    acc = spec["acceleration"]
    return run_simulated(Plan.from_dict(plan_d), run_dir, sample=sample or spec["sample"],
                         seed=spec["seed"], sensor_shape=tuple(spec["sensor_shape"]),
                         lamp_drift=LampDrift(**spec["lamp_drift"]),
                         acceleration=math.inf if acc == "inf" else float(acc),
                         store_images=store_images, config=config_from_dict(cfg), **kwargs)
