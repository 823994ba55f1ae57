"""Rig configuration: the ``rig.toml`` schema, read with :mod:`tomllib`.

Example (every key optional except the ports of the devices you use)::

    name = "seed rig"

    [geometry]                       # rig.kinematics: travel and view limits
    min_separation_deg = 10          # light arm vs camera
    limits_deg = { arm = [10, 170], yaw = [-95, 95], tilt = [-95, 95], spin = [-180, 180] }

    [stages.light]                   # SHOT-702 driving (arm, yaw)
    port = "/dev/ttyUSB0"
    pulses_per_degree = [400, 400]   # never hard-coded in the drivers
    [stages.sample]                  # SHOT-702 driving (tilt, spin)
    port = "/dev/ttyUSB1"
    pulses_per_degree = [400, 400]

    [filters]                        # FW102C-dialect turret
    port = "/dev/ttyUSB2"
    positions = 16
    band_slots = []                  # slot of band k (default k + 1)

    [spectroradiometer]              # PR-655/670 instead of turret + camera
    port = "/dev/ttyUSB3"            # (measure --instrument spectroradiometer)
    model = "PR-655"

    [camera]
    backend = "dcam"                 # "dcam" (pylablib), "micromanager", "sim"
    roi = [622, 462, 100, 100]       # sample region (x, y, w, h), unbinned pixels
    full_scale = 4095
    gain_e_per_dn = 4.5              # conversion and read noise: HDR weights, ROI SNR
    read_noise_dn = 2.0

    [hdr]                            # rig.plan.HDRPolicy fields
    start_s = 0.05
    factor = 4.0

    [timing]                         # rig.timing.TimingModel fields (planner + simulator)
    stage_speed_pps = 4000
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from rig.config_schema import check_config
from rig.errors import RigError
from rig.instrument import INSTRUMENTS
from rig.kinematics import RigGeometry
from rig.plan import HDRPolicy
from rig.timing import TimingModel

#: stage controller name -> the kinematic axes it drives (controller axes 1, 2)
STAGE_AXES = {"light": ("arm", "yaw"), "sample": ("tilt", "spin")}


@dataclass(frozen=True)
class StageConfig:
    port: str | None = None
    pulses_per_degree: tuple[float, float] = (400.0, 400.0)


@dataclass(frozen=True)
class RigConfig:
    """A parsed ``rig.toml`` (see module docstring)."""

    name: str = "simulated rig"
    geometry: RigGeometry = RigGeometry()
    stages: dict = field(default_factory=lambda: {k: StageConfig() for k in STAGE_AXES})
    filter_port: str | None = None
    filter_positions: int = 16
    band_slots: tuple[int, ...] = ()
    camera_backend: str = "sim"
    spectro_port: str | None = None
    spectro_model: str = "PR-655"
    roi: tuple[int, int, int, int] | None = None
    full_scale: float = 4095.0
    gain_e_per_dn: float = 4.5
    read_noise_dn: float = 2.0
    hdr: HDRPolicy = HDRPolicy()
    timing: TimingModel = TimingModel()

    def slot(self, band: int) -> int:
        """Filter slot (1-based) of band index ``band``."""
        return int(self.band_slots[band]) if self.band_slots else int(band) + 1

    def pulses_per_degree(self) -> dict[str, float]:
        """Kinematic axis -> pulses per degree."""
        return {axis: float(self.stages[ctrl].pulses_per_degree[i])
                for ctrl, axes in STAGE_AXES.items() for i, axis in enumerate(axes)}

    def to_dict(self) -> dict:
        """The ``rig.toml`` layout as plain values (inverse: :func:`config_from_dict`)."""
        d = {"name": self.name,
             "geometry": {"min_separation_deg": self.geometry.min_separation_deg,
                          "limits_deg": {k: list(v) for k, v in self.geometry.limits_deg.items()}},
             "stages": {k: {"port": v.port, "pulses_per_degree": list(v.pulses_per_degree)}
                        for k, v in self.stages.items()},
             "filters": {"port": self.filter_port, "positions": self.filter_positions,
                         "band_slots": list(self.band_slots)},
             "spectroradiometer": {"port": self.spectro_port, "model": self.spectro_model},
             "camera": {"backend": self.camera_backend, "full_scale": self.full_scale,
                        "gain_e_per_dn": self.gain_e_per_dn, "read_noise_dn": self.read_noise_dn,
                        "roi": None if self.roi is None else list(self.roi)},
             "hdr": dataclasses.asdict(self.hdr), "timing": dataclasses.asdict(self.timing)}
        return _drop_none(d)


def _drop_none(d):
    """TOML has no null: keys whose value is None are left out."""
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


def format_toml(d: dict) -> str:
    """``rig.toml`` text of a :meth:`RigConfig.to_dict` (plain values, nested tables)."""
    def value(v) -> str:
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        return repr(v).lower() if isinstance(v, bool) else repr(v)

    lines = [f"{k} = {value(v)}" for k, v in d.items() if not isinstance(v, dict)]

    def table(name: str, t: dict) -> None:
        plain = {k: v for k, v in t.items()
                 if not isinstance(v, dict) or k == "limits_deg"}
        lines.extend(["", f"[{name}]", *(f"{k} = {value(v)}" for k, v in plain.items())])
        for k, v in t.items():
            if isinstance(v, dict) and k != "limits_deg":
                table(f"{name}.{k}", v)

    for k, v in d.items():
        if isinstance(v, dict):
            table(k, v)
    return "\n".join(lines)


def _section(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise RigError(f"rig config: [{key}] must be a table, got {type(value).__name__}")
    return value


def config_from_dict(data: dict) -> RigConfig:
    """Build a :class:`RigConfig` from parsed TOML (or :meth:`RigConfig.to_dict`), checked
    first against the schema (:func:`rig.config_schema.check_config`)."""
    check_config(data)
    geo = _section(data, "geometry")
    limits = {a: tuple(float(v) for v in geo.get("limits_deg", {}).get(a, lim))
              for a, lim in RigGeometry().limits_deg.items()}
    geometry = RigGeometry(limits, float(geo.get("min_separation_deg", 10.0)))
    stages = {}
    for ctrl in STAGE_AXES:
        s = _section(_section(data, "stages"), ctrl)
        ppd = tuple(float(v) for v in s.get("pulses_per_degree", (400.0, 400.0)))
        stages[ctrl] = StageConfig(s.get("port"), ppd)
    filters, camera = _section(data, "filters"), _section(data, "camera")
    spectro = _section(data, "spectroradiometer")
    roi = camera.get("roi")
    return RigConfig(
        name=str(data.get("name", "rig")), geometry=geometry, stages=stages,
        filter_port=filters.get("port"), filter_positions=int(filters.get("positions", 16)),
        band_slots=tuple(int(v) for v in filters.get("band_slots", ())),
        camera_backend=str(camera.get("backend", "sim")),
        spectro_port=spectro.get("port"), spectro_model=str(spectro.get("model", "PR-655")),
        roi=None if roi is None else tuple(int(v) for v in roi),
        full_scale=float(camera.get("full_scale", 4095)),
        gain_e_per_dn=float(camera.get("gain_e_per_dn", 4.5)),
        read_noise_dn=float(camera.get("read_noise_dn", 2.0)),
        hdr=HDRPolicy(**data.get("hdr", {})), timing=TimingModel(**data.get("timing", {})))


def load_config(path: str | Path) -> RigConfig:
    """Read ``rig.toml``; errors name the file and the offending key."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise
    except tomllib.TOMLDecodeError as exc:
        raise RigError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return config_from_dict(data)
    except (TypeError, ValueError, RigError) as exc:
        raise RigError(f"{path}: {exc}") from None


@dataclass
class HardwareDevices:
    """Drivers of a real rig opened from a :class:`RigConfig` (same attributes as the
    simulated rig's ``RigDevices``: ``light_stage``, ``sample_stage``, ``filters``, ``camera``)."""

    light_stage: object
    sample_stage: object
    filters: object
    camera: object
    spectro: object = None

    def close(self) -> None:
        for d in (self.light_stage, self.sample_stage, self.filters, self.spectro):
            if d is not None:
                d.t.close()
        if self.camera is not None:
            self.camera.close()


def open_devices(config: RigConfig, instrument: str = "camera") -> HardwareDevices:
    """Open the devices of ``config`` that ``instrument`` measures with.

    ``"camera"``: both stages, the filter turret and the camera; ``"spectroradiometer"``:
    both stages and the PR-655/670 (no turret, no camera). Ports, pulses per degree and the
    filter count come from the configuration.
    """
    from rig.drivers import camera as cameras
    from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c

    if instrument not in INSTRUMENTS:
        raise RigError(f"unknown instrument {instrument!r}; known {list(INSTRUMENTS)}")
    spectro = instrument == "spectroradiometer"
    missing = [k for k, v in config.stages.items() if not v.port]
    if spectro and not config.spectro_port:
        missing.append("spectroradiometer")
    if not spectro and not config.filter_port:
        missing.append("filters")
    if missing:
        raise RigError(f"rig config: ports missing for {missing}")
    backends = {"dcam": cameras.DcamCamera, "micromanager": cameras.MicroManagerCamera}
    if not spectro and config.camera_backend not in backends:
        raise RigError(f"rig config [camera]: backend {config.camera_backend!r} is not a real "
                       f"camera; known {sorted(backends)} (use --simulate for the simulator)")
    stages = {k: sigmakoki_shot702.connect(v.port, v.pulses_per_degree)
              for k, v in config.stages.items()}
    if spectro:
        return HardwareDevices(stages["light"], stages["sample"], None, None,
                               photoresearch_pr655.connect(config.spectro_port,
                                                           config.spectro_model))
    return HardwareDevices(stages["light"], stages["sample"],
                           thorlabs_fw102c.connect(config.filter_port, config.filter_positions),
                           backends[config.camera_backend]())
