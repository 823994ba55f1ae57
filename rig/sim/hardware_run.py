"""A whole measurement on the hardware code path, with the simulators behind ptys.

What ``spectracad measure --config rig.toml`` does on a real rig, with every serial device
replaced by its simulator on a pseudo-terminal (and the camera by :class:`SimCamera`): the
real drivers opened by port name through pyserial, the :class:`rig.runner.Runner` with the
hardware hooks (wall-clock time, nothing restored), the stages homed before the first step,
a fault pause ending the run (``stop_on_fault``: nobody is there to resume it). Used by the
serial fault tests and ``bench/rig_faults.py`` (issue 18, fault 6).

The simulated clock runs in real time scaled by ``acceleration`` (not virtual): the
spectroradiometer's and the camera's noise then come from one seeded stream each, so a run
that measures every pose exactly once records the same samples as a clean run, bit for bit,
whatever the serial line did.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from rig.config import HardwareDevices, RigConfig
from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c
from rig.journal import Journal
from rig.plan import Plan
from rig.runner import Runner
from rig.sim.faults import FaultPlan
from rig.sim.rig import SimRig
from rig.sim.samples import sample_from_spec, spectralon
from rig.sim.timing import SimClock
from rig.sim.world import SimWorld
from rig.store import ImageStore

#: simulated seconds per wall-clock second: moves and integrations cost well under 1 ms
ACCELERATION = 1e4


@dataclass
class HardwareRun:
    """Outcome of :func:`run_on_ptys`.

    Attributes
    ----------
    state, fault : the runner's final state and fault message ("" when none)
    samples : (S, 4) float64, per recorded sample: step, band, pose, signal
    spectra : (S, K, 2) spectra of a spectroradiometer run ((0,) for the camera)
    retries, reconnects : per device, from :attr:`rig.transport.Transport.stats`
    injected : per device, the faults injected ((index, command, fault) lists)
    retry_log : per device, the reasons of the retries (the exchange history's ``retry``)
    wall_s : wall-clock duration of the run (s)
    """

    state: str
    fault: str
    samples: np.ndarray
    spectra: np.ndarray
    retries: dict = field(default_factory=dict)
    reconnects: dict = field(default_factory=dict)
    injected: dict = field(default_factory=dict)
    retry_log: dict = field(default_factory=dict)
    wall_s: float = 0.0


def connect_devices(ports: dict[str, str], config: RigConfig, instrument: str, camera, *,
                    timeout: float, measure_timeout_s: float) -> HardwareDevices:
    """The drivers :func:`rig.config.open_devices` opens, with short timeouts for tests."""
    ppd = {k: v.pulses_per_degree for k, v in config.stages.items()}
    stages = {k: sigmakoki_shot702.connect(ports[k], ppd[k], timeout=timeout)
              for k in ("light", "sample")}
    if instrument == "spectroradiometer":
        spectro = photoresearch_pr655.connect(ports["spectro"], config.spectro_model,
                                              timeout=timeout,
                                              measure_timeout_s=measure_timeout_s)
        return HardwareDevices(stages["light"], stages["sample"], None, None, spectro)
    filters = thorlabs_fw102c.connect(ports["filters"], config.filter_positions, timeout=timeout)
    filters.move_timeout_s = max(filters.move_timeout_s, 3 * timeout)
    return HardwareDevices(stages["light"], stages["sample"], filters, camera)


def run_on_ptys(plan: Plan, run_dir, *, instrument: str = "spectroradiometer",
                sample: str = "plastic", seed: int = 0,
                faults: dict[str, FaultPlan] | None = None, config: RigConfig | None = None,
                acceleration: float = ACCELERATION, timeout: float = 0.2,
                measure_timeout_s: float = 0.5, sensor_shape=(16, 16)) -> HardwareRun:
    """Run ``plan`` on the hardware code path against pty simulators with ``faults``.

    Parameters
    ----------
    plan : ordered Plan (``spectro_plan`` for the spectroradiometer)
    run_dir : a new run directory
    instrument : "spectroradiometer" or "camera"
    sample : virtual sample spec; seed: noise seed of the simulated instruments
    faults : device name ("light", "sample", "filters", "spectro") -> FaultPlan
    timeout, measure_timeout_s : wall-clock timeouts of a query and of ``M5`` (s): a
        dropped reply costs this much
    """
    config = config or RigConfig()
    virtual, white = sample_from_spec(sample), spectralon()
    world = SimWorld(virtual, clock=SimClock(acceleration), timing=config.timing)
    t0 = time.monotonic()
    with SimRig(virtual, world=world, faults=faults, seed=seed,
                pulses_per_degree=config.stages["light"].pulses_per_degree[0],
                camera_kwargs={"sensor_shape": tuple(sensor_shape)}) as rig:
        devices = connect_devices(rig.ports, config, instrument, rig.camera, timeout=timeout,
                                  measure_timeout_s=measure_timeout_s)
        retry_log = _record_retries(devices)

        def select_target(name: str) -> None:
            world.sample = white if name == "white" else virtual

        try:
            runner = Runner(plan, devices, run_dir, config=config, select_target=select_target,
                            stop_on_fault=True, meta={"sample": sample, "instrument": instrument})
            devices.light_stage.home()       # as `measure --config`: the origin is the home
            devices.sample_stage.home()
            runner.run()
            runner.journal.close()
            drivers = {"light": devices.light_stage, "sample": devices.sample_stage,
                       "filters": devices.filters, "spectro": devices.spectro}
            drivers = {k: d for k, d in drivers.items() if d is not None}
            out = _outcome(runner, run_dir, drivers, rig, instrument)
            out.retry_log = retry_log
        finally:
            devices.light_stage.t.close()
            devices.sample_stage.t.close()
            for d in (devices.filters, devices.spectro):
                if d is not None:
                    d.t.close()
    out.wall_s = time.monotonic() - t0
    return out


def _outcome(runner: Runner, run_dir, drivers: dict, rig: SimRig, instrument: str) -> HardwareRun:
    with Journal(run_dir) as j:
        recorded = j.samples()
    samples = np.array([[s.step, s.band, s.pose, s.signal] for s in recorded], dtype=float)
    if instrument == "spectroradiometer":
        store = ImageStore(run_dir)
        spectra = np.array([store.get(s.images[0], mmap=False) for s in recorded])
    else:
        spectra = np.zeros(0)
    return HardwareRun(
        state=str(runner.state), fault=runner.fault, samples=samples.reshape(-1, 4),
        spectra=spectra,
        retries={k: d.t.stats.retries for k, d in drivers.items()},
        reconnects={k: d.t.stats.reconnects for k, d in drivers.items()},
        injected={k: list(rig.servers[k].faults.injected) for k in drivers})


def _record_retries(devices: HardwareDevices) -> dict[str, list[str]]:
    """Device -> reasons of its retries, as they happen (the history keeps only the last
    exchanges of a long run)."""
    drivers = {"light": devices.light_stage, "sample": devices.sample_stage,
               "filters": devices.filters, "spectro": devices.spectro}
    log: dict[str, list[str]] = {}
    for name, d in drivers.items():
        if d is not None:
            reasons = log.setdefault(name, [])
            d.t.stats.listeners.append(
                lambda ex, reasons=reasons: ex.direction == "retry"
                and reasons.append(ex.data.decode("ascii", errors="replace")))
    return log


#: the faults of a mixed storm (issue 18): the rate is split evenly over them
STORM = ("drop", "garble", "corrupt", "ng", "disconnect", "limit")


def storm(total: float, seed: int, faults=STORM, downtime_s: float = 0.02) -> FaultPlan:
    """A FaultPlan injecting ``total`` faults per command, spread evenly over ``faults``."""
    return FaultPlan(seed=seed, rates={f: total / len(faults) for f in faults},
                     downtime_s=downtime_s)


def on_every_device(make, seed: int, devices=("light", "sample", "filters", "spectro")) -> dict:
    """Device -> FaultPlan from ``make(seed)``, each device with its own seed."""
    return {name: make(seed * 10 + i) for i, name in enumerate(devices)}
