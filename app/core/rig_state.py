"""Qt-free evented models of the Measurement tab (connection, devices, camera, plan, run).

Like :mod:`app.core.state`, each model is a psygnal evented dataclass changed only on the GUI
thread: a widget sets one value from a slot and redraws itself from the model's events.
Arrays travel inside small frozen records compared by identity (``eq=False``), so a new
frame or coverage always emits and no array is ever compared element-wise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from psygnal import evented

from rig.runner import RunState

#: device name -> label of the serial ports a real rig needs
PORT_DEVICES = {"light": "Light arm stage (SHOT-702)", "sample": "Sample stage (SHOT-702)",
                "filters": "Filter turret (FW102C)"}
#: virtual samples offered for the simulated rig (rig.sim.samples.sample_from_spec)
SIM_SAMPLES = ("lambert:0.5", "red-satin", "plastic", "gold", "copper", "spectralon")


@dataclass(frozen=True)
class ConnectSpec:
    """What to connect to: the simulated rig (sample, time acceleration, injected faults)
    or real devices on serial ports (``ports`` device -> port, a camera backend)."""

    mode: str = "simulated"
    sample: str = "lambert:0.5"
    acceleration: float = 1000.0
    ports: dict = field(default_factory=dict, compare=False)
    camera_backend: str = "dcam"
    config_file: str = ""
    faults: dict = field(default_factory=dict, compare=False)
    timeout_s: float = 0.5
    sensor_shape: tuple[int, int] = (48, 64)
    seed: int = 0


@dataclass(frozen=True)
class DeviceStatus:
    """One reading of every device: stage positions (axis -> degrees), filter slot, flags."""

    positions: dict
    filter_slot: int
    stage_busy: bool = False
    limits: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A camera frame (uint16, h x w), its metadata and the saturation level (ADU)."""

    frame: np.ndarray
    meta: dict
    saturation_adu: int

    @property
    def n_saturated(self) -> int:
        return int(np.count_nonzero(self.frame >= self.saturation_adu))


@dataclass(frozen=True, eq=False)
class Coverage:
    """Directions of a plan and what is measured so far (radians; signal in DN/s).

    ``planned`` (P, 4) local angles of every pose; ``measured`` (K,) indices of the
    poses with committed samples, ``signal`` (K,) their mean band signal.
    """

    planned: np.ndarray
    measured: np.ndarray
    signal: np.ndarray


@evented
@dataclass
class ConnectionModel:
    """The connect form: simulated rig or serial ports."""

    mode: str = "simulated"
    sample: str = "lambert:0.5"
    acceleration: float = 1000.0
    ports: dict = field(default_factory=lambda: dict.fromkeys(PORT_DEVICES, ""))
    camera_backend: str = "dcam"
    config_file: str = ""

    def to_spec(self, **extra) -> ConnectSpec:
        return ConnectSpec(mode=self.mode, sample=self.sample, acceleration=self.acceleration,
                           ports=dict(self.ports), camera_backend=self.camera_backend,
                           config_file=self.config_file, **extra)


@evented
@dataclass
class DeviceModel:
    """Connected rig and its last status; ``operation`` names the command in progress."""

    connected: bool = False
    description: str = ""
    status: DeviceStatus | None = None
    operation: str = ""
    n_slots: int = 16


@evented
@dataclass
class CameraModel:
    """Exposure (s), live mode and the last frame."""

    exposure_s: float = 0.02
    live: bool = False
    snapshot: Snapshot | None = None


@evented
@dataclass
class PlanModel:
    """The plan editor's values; ``estimate`` is the planner's answer (text) for them."""

    step_deg: float = 45.0
    theta_min_deg: float = 0.0
    theta_max_deg: float = 80.0
    bands: str = "all"
    isotropic: bool = True
    #: rig.symmetry.SYMMETRIES key; mirror reductions apply to anisotropic (4-D) grids only
    symmetry: str = "none"
    reciprocal: bool = True
    hdr_start_s: float = 0.05
    hdr_factor: float = 4.0
    hdr_max_frames: int = 8
    white_every: int = 40
    estimate: str = ""
    n_poses: int = 0


@evented
@dataclass
class RunModel:
    """The acquisition: state, progress (:class:`rig.runner.Progress`), coverage, result."""

    state: str = RunState.IDLE
    progress: object = None
    message: str = ""
    run_dir: str = ""
    result: str = ""
    coverage: Coverage | None = None


@evented
@dataclass
class MaterialListModel:
    """Material files measured in this session (paths usable wherever a material name is)."""

    materials: tuple[str, ...] = ()

    def add(self, path: str) -> None:
        if path not in self.materials:
            self.materials = (*self.materials, path)


class RigState:
    """All models of one Measurement tab."""

    def __init__(self):
        self.connection = ConnectionModel()
        self.devices = DeviceModel()
        self.camera = CameraModel()
        self.plan = PlanModel()
        self.run = RunModel()
        self.library = MaterialListModel()
