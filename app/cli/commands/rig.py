"""``spectracad rig``: serial ports and manual control of the rig (or the simulated rig).

Examples::

    spectracad rig ports
    spectracad rig home --config rig.toml
    spectracad rig jog tilt 5 --config rig.toml        # relative move of one axis (degrees)
    spectracad rig filter 3 --simulate
    spectracad rig snap --simulate --exposure 0.1 --out frame.npy
    spectracad rig status --simulate
    spectracad rig config --check --config rig.toml    # validate, print the effective config
"""

from __future__ import annotations

import contextlib

from app.cli import values as V
from rig.kinematics import AXES

ACTIONS = ("ports", "status", "home", "jog", "filter", "snap", "config")


def register(sub) -> None:
    p = sub.add_parser("rig", help="serial ports and manual rig control", description=__doc__,
                       formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("action", choices=ACTIONS)
    p.add_argument("args", nargs="*", help="jog: AXIS DEGREES; filter: N")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--config", help="rig.toml of the real rig")
    src.add_argument("--simulate", action="store_true", help="use the simulated rig")
    p.add_argument("--sample", default="lambert:0.5", help="virtual sample (--simulate)")
    p.add_argument("--exposure", type=V.float_in(1e-6, 3600, unit="s"), default=0.05,
                   help="snap exposure (s)")
    p.add_argument("--out", help="snap: save the frame (.npy)")
    p.add_argument("--check", action="store_true",
                   help="config: validate rig.toml (no device opened) and print the effective "
                        "configuration, defaults included")
    p.set_defaults(func=run)


def list_ports() -> list[tuple[str, str, str]]:
    """(device, description, hardware id) of every serial port pyserial sees."""
    from serial.tools import list_ports as lp

    return [(p.device, p.description, p.hwid) for p in sorted(lp.comports())]


@contextlib.contextmanager
def _devices(args):
    if args.simulate:
        import math

        from rig.sim.rig import SimRig

        with SimRig(args.sample, acceleration=math.inf,
                    camera_kwargs={"sensor_shape": (64, 64)}) as sim:
            devices = sim.connect()
            try:
                yield devices
            finally:
                devices.close()
        return
    if not args.config:
        raise ValueError("rig control needs --config rig.toml or --simulate")
    from rig.config import load_config, open_devices

    devices = open_devices(load_config(args.config))
    try:
        yield devices
    finally:
        devices.close()


def _status(devices) -> str:
    light, sample = devices.light_stage.status(), devices.sample_stage.status()
    deg = (*light.positions_deg, *sample.positions_deg)
    pos = ", ".join(f"{a} {d:+.3f}°" for a, d in zip(AXES, deg, strict=True))
    return f"{pos}; filter {devices.filters.position()}"


def _jog(devices, words) -> None:
    if len(words) != 2 or words[0] not in AXES:
        raise ValueError(f"jog needs AXIS DEGREES with AXIS one of {AXES}, got {words}")
    axis, delta = words[0], float(words[1])
    ctrl = devices.light_stage if axis in ("arm", "yaw") else devices.sample_stage
    number = 1 if axis in ("arm", "tilt") else 2
    ctrl.move_relative_deg(number, delta).wait()


def run(args) -> int:
    if args.action == "ports":
        ports = list_ports()
        for dev, desc, hwid in ports:
            print(f"{dev}\t{desc}\t{hwid}")
        if not ports:
            print("no serial ports found")
        return 0
    if args.action == "config":
        return _config(args)
    with _devices(args) as dev:
        if args.action == "home":
            dev.light_stage.home()
            dev.sample_stage.home()
        elif args.action == "jog":
            _jog(dev, args.args)
        elif args.action == "filter":
            if len(args.args) != 1:
                raise ValueError(f"filter needs one slot number, got {args.args}")
            dev.filters.set_position(int(args.args[0]))
        elif args.action == "snap":
            _snap(dev, args)
        print(_status(dev))
    return 0


def _snap(dev, args) -> None:
    import numpy as np

    dev.camera.exposure_s = args.exposure
    frame, meta = dev.camera.acquire()
    sat = int((frame >= meta.get("saturation_adu", 4095)).sum())
    print(f"frame {frame.shape} {frame.dtype}: min {frame.min()}, mean {frame.mean():.1f}, "
          f"max {frame.max()}, {sat} saturated pixels, exposure {args.exposure:g} s")
    if args.out:
        np.save(args.out, frame)
        print(f"wrote {args.out}")


def _config(args) -> int:
    """``rig config --check``: the effective configuration as TOML (defaults filled in)."""
    from rig.config import RigConfig, format_toml, load_config

    if not args.check:
        raise ValueError("rig config needs --check (validate and print the configuration)")
    config = load_config(args.config) if args.config else RigConfig()
    print(f"# effective configuration of {args.config or 'the simulated rig'}: valid")
    print(format_toml(config.to_dict()))
    return 0
