"""The whole simulated rig in one object: world, simulators behind ptys, connected drivers.

>>> with SimRig(sample="red-satin", acceleration=1000) as rig:   # doctest: +SKIP
...     devices = rig.connect()
...     devices.sample_stage.move_and_confirm("W", (10.0, 0.0))
...     frame, meta = devices.camera.acquire()

Stage controllers (SHOT-702, two axes each): ``light`` drives (arm, yaw), ``sample``
drives (tilt, spin) of :data:`rig.kinematics.AXES`. The filter wheel has 16 slots; the
spectroradiometer is a PR-655.
"""

from __future__ import annotations

from dataclasses import dataclass

from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c
from rig.sim.faults import FaultPlan
from rig.sim.pty import PtyServer
from rig.sim.samples import VirtualSample, sample_from_spec
from rig.sim.sim_camera import SimCamera
from rig.sim.sim_fw102c import SimFW102C
from rig.sim.sim_pr655 import SimPR655
from rig.sim.sim_shot702 import SimShot702
from rig.sim.timing import SimClock
from rig.sim.world import SimWorld, SimWorldHooks
from rig.timing import TimingModel

#: controller name -> the two world axes it drives
STAGE_AXES = {"light": ("arm", "yaw"), "sample": ("tilt", "spin")}


@dataclass
class RigDevices:
    """Connected drivers of a (simulated or real) rig."""

    light_stage: sigmakoki_shot702.Shot702
    sample_stage: sigmakoki_shot702.Shot702
    filters: thorlabs_fw102c.FW102C
    spectro: photoresearch_pr655.PR655
    camera: object

    def close(self) -> None:
        for driver in (self.light_stage, self.sample_stage, self.filters, self.spectro):
            driver.t.close()


class SimRig:
    """Start every simulator behind its own pty.

    Parameters
    ----------
    sample : VirtualSample or spec string (:func:`sample_from_spec`).
    geometry : stage -> local angles callable for the world (default the kinematics).
    acceleration : simulated seconds per wall-clock second (``math.inf``: virtual clock).
    faults : mapping device name ("light", "sample", "filters", "spectro") -> FaultPlan.
    pulses_per_degree : of every stage axis.
    seed : seed of the camera and spectroradiometer noise.
    camera_kwargs : passed to :class:`SimCamera` (e.g. a small ``sensor_shape`` for tests).
    """

    def __init__(self, sample: VirtualSample | str = "lambert:0.5", geometry=None, *,
                 acceleration: float = 1000.0, faults: dict[str, FaultPlan] | None = None,
                 pulses_per_degree: float = 400.0, timing: TimingModel | None = None,
                 seed: int = 0, camera_kwargs: dict | None = None, world: SimWorld | None = None):
        if isinstance(sample, str):
            sample = sample_from_spec(sample)
        self.pulses_per_degree = (pulses_per_degree, pulses_per_degree)
        timing = timing or TimingModel(pulses_per_degree=pulses_per_degree)
        self.world = world or SimWorld(sample, geometry, clock=SimClock(acceleration),
                                       timing=timing)
        faults = faults or {}
        self.devices = {name: SimShot702(self.world, axes, self.pulses_per_degree)
                        for name, axes in STAGE_AXES.items()}
        self.devices["filters"] = SimFW102C(self.world, self.world.timing.filter_slots)
        self.devices["spectro"] = SimPR655(self.world, seed=seed)
        self.servers = {name: PtyServer(dev, faults.get(name), name=f"tty{name}")
                        for name, dev in self.devices.items()}
        self.camera = SimCamera(self.world, seed=seed, **(camera_kwargs or {}))

    @property
    def ports(self) -> dict[str, str]:
        """Device name -> serial port path (for ``open_transport`` or a rig config file)."""
        return {name: server.port for name, server in self.servers.items()}

    def start(self) -> SimRig:
        for server in self.servers.values():
            server.start()
        return self

    def stop(self) -> None:
        for server in self.servers.values():
            server.stop()

    def __enter__(self) -> SimRig:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def run_hooks(self) -> SimWorldHooks:
        """The runner's hooks of this rig (``Runner(..., hooks=rig.run_hooks())``): the
        simulated clock, and the world put back on resume."""
        return SimWorldHooks(self.world)

    def connect(self, timeout: float = 0.5) -> RigDevices:
        """Drivers on the simulators' ports, through real pyserial."""
        ports, ppd = self.ports, self.pulses_per_degree
        return RigDevices(
            light_stage=sigmakoki_shot702.connect(ports["light"], ppd, timeout=timeout),
            sample_stage=sigmakoki_shot702.connect(ports["sample"], ppd, timeout=timeout),
            filters=thorlabs_fw102c.connect(ports["filters"], self.world.timing.filter_slots,
                                            timeout=timeout),
            spectro=photoresearch_pr655.connect(ports["spectro"], timeout=timeout),
            camera=self.camera,
        )
