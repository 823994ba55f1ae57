"""Golden outputs of the render and measurement paths (issue 11: "behaviour unchanged: prove it").

Run once on the commit *before* a refactoring to record what the product produces, and
by ``tests/test_golden.py`` after it to compare:

    python -m tests.golden.make_golden OUT_DIR      # writes OUT_DIR/<case>.npz

Each render case goes through the command line (``spectracad render``: sRGB PNG, the N-band
TIFF, the six-primary signal TIFF) and through the Python API for what the CLI does not
write (XYZ, probe values). The measurement case is a seeded simulated acquisition
(``spectracad measure --simulate``); its material file's datasets are recorded.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
import tifffile
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
CAD = ROOT / "tests" / "data" / "cad"
SIZE = (200, 150)
#: pixels probed in every render case (x, y), fractions of the image size
PROBES = ((0.5, 0.5), (0.4, 0.6), (0.62, 0.45))

#: case -> (part file, extra CLI flags): together they cover the materials, illuminants
#: (smooth, spiky, blackbody), wavelength steps, estimators, a multi-part material map
CASES = {
    "demo": (ROOT / "resources" / "demo" / "demo_part.step", []),
    "soapbox_fl11": (CAD / "ec_soapbox-A.stp",
                     ["--illuminant", "FL11", "--wavelength-step", "10", "--material", "glossy-plastic"]),
    "bottle_A": (CAD / "bottle.brep", ["--illuminant", "A", "--material", "metal", "--view", "front",
                                       "--prior", "markov:0.98"]),
    "as1_map": (CAD / "as1-oc-214-mat.stp", ["--illuminant", "blackbody:3200", "--material", "matte-paint",
                                             "--light=-0.3,0.4,-0.8", "--light=point:200,-300,400@0.5"]),
}
MEASURE = ["measure", "--simulate", "--sample", "red-satin", "--step", "45", "--seed", "1"]


def _cli(argv: list[str]) -> None:
    from app.cli import main

    code = main([str(a) for a in argv])
    if code != 0:
        raise RuntimeError(f"spectracad {' '.join(map(str, argv))} exited {code}")


def render_case(name: str, tmp: Path) -> dict[str, np.ndarray]:
    """Every output of one render case as arrays."""
    part, flags = CASES[name]
    size = ["--width", SIZE[0], "--height", SIZE[1]]
    _cli(["render", part, *size, *flags, "--out", tmp / "s.png", "--bands-out", tmp / "b.tiff"])
    _cli(["render", part, *size, *flags, "--display", "six-primary", "--out", tmp / "p.png",
          "--signals-out", tmp / "sig.tiff"])
    out = {"srgb": np.asarray(Image.open(tmp / "s.png")), "bands": tifffile.imread(tmp / "b.tiff"),
           "six_srgb": np.asarray(Image.open(tmp / "p.png")),
           "six_signals": tifffile.imread(sorted(tmp.glob("sig*.tiff"))[0])}
    out.update(_api_case(part, flags))
    return out


def _api_case(part: Path, flags: list) -> dict[str, np.ndarray]:
    """XYZ and probe values through the Python API with the same settings as the CLI run."""
    from app.cli.commands import render as render_cmd
    from app.core.pipeline import Pipeline

    parser = _render_parser(render_cmd)
    args = parser.parse_args([str(part), "--width", str(SIZE[0]), "--height", str(SIZE[1]), *map(str, flags)])
    pipe = Pipeline.from_settings(render_cmd.settings_from_args(args))
    frame = pipe.render()
    out = {"XYZ": np.asarray(frame.XYZ, np.float32), "hit": np.asarray(frame.hit)}
    for i, (fx, fy) in enumerate(PROBES):
        p = pipe.probe(int(fx * SIZE[0]), int(fy * SIZE[1]))
        if not p["hit"]:
            continue
        for key in ("spectrum", "XYZ", "Lab", "theta_i_deg", "visibility"):
            out[f"probe{i}_{key}"] = np.asarray(p[key], float)
        for group, c in p["bands"].items():
            out[f"probe{i}_bands_{group}"] = np.asarray(c, float)
    return out


def _render_parser(render_cmd):
    import argparse

    sub = argparse.ArgumentParser().add_subparsers()
    render_cmd.register(sub)
    return sub.choices["render"]


def measure_case(tmp: Path) -> dict[str, np.ndarray]:
    """Every dataset of a seeded simulated measurement's material file."""
    path = tmp / "satin45.h5"
    _cli([*MEASURE, "--out", path, "--run-dir", tmp / "run"])
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda key, obj: out.__setitem__(key, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
    return {k: np.asarray(v) for k, v in out.items() if np.asarray(v).dtype.kind in "biuf"}


def generate(out_dir: Path, names=None) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names or [*CASES, "measure"]:
        with tempfile.TemporaryDirectory() as tmp:
            arrays = measure_case(Path(tmp)) if name == "measure" else render_case(name, Path(tmp))
        path = out_dir / f"{name}.npz"
        np.savez_compressed(path, **arrays)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in generate(Path(sys.argv[1]), sys.argv[2:] or None):
        print(p, f"{p.stat().st_size / 1e6:.2f} MB")
