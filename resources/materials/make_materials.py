"""Regenerate the bundled materials (spectral/brdf/data/*.h5) from analytic models.

Each material is an analytic spectral BRDF (:mod:`spectral.analytic`) sampled through
the default band model (``spectral.BandModel.default()``: xenon × 16 band-pass filters
400–700 nm × KAF-8300) at the nodes of an angle grid: c = H (f cos θi), the signal the
seed's rig would measure without noise. The output is deterministic (no random numbers),
so re-running the script reproduces the committed files' signals exactly.

Usage::

    .venv/bin/python resources/materials/make_materials.py            # all materials
    .venv/bin/python resources/materials/make_materials.py red-satin  # some
    .venv/bin/python resources/materials/make_materials.py --out /tmp/m

The list of materials, their models and grids is :data:`MATERIALS`; real measured
materials imported through VMSC (``spectral.importers``) are :data:`IMPORTED`. README.md
in this directory describes each one and why its grid was chosen.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # run as a script from a source checkout

from spectral.brdf.analytic import (  # noqa: E402
    AnisotropicSatin,
    GlossyPlastic,
    Lambertian,
    Metal,
    sigmoid_spectrum,
)
from spectral.brdf.grid import AngleGrid  # noqa: E402
from spectral.brdf.library import LIBRARY_DIR  # noqa: E402
from spectral.brdf.materials import AnalyticMaterial  # noqa: E402
from spectral.brdf.tables import MeasuredBRDF  # noqa: E402
from spectral.estimation.bands import BandModel  # noqa: E402


def _degrees(step: float, stop: float, inclusive: bool) -> np.ndarray:
    return np.radians(np.arange(0.0, stop + (1e-9 if inclusive else -1e-9), step))


def satin_fine_grid() -> AngleGrid:
    """Full 4D, θi/θo every 5° to 80°, φi every 30°, φo every 10° (125 k cells, ~3 MB).

    A 5° full 4D grid (17·72·17·72 = 1.5 M cells, 96 MB) is far too big to bundle; the
    specular peak of the satin is narrow in θ and broad along the threads, so θ gets
    the 5° steps and φ coarser ones, keeping the anisotropy (no isotropic folding).
    """
    theta = _degrees(5.0, 80.0, True)
    return AngleGrid("full4d", {"theta_i": theta, "phi_i": _degrees(30.0, 360.0, False),
                                "theta_o": theta, "phi_o": _degrees(10.0, 360.0, False)})


def matte_paint_reflectance(wavelengths) -> np.ndarray:
    """Yellow-ochre matte paint: ~8 % below 480 nm rising to ~70 % past 560 nm."""
    return sigmoid_spectrum(wavelengths, 0.08, 0.70, 525.0, 18.0)


@dataclass(frozen=True)
class Spec:
    """One bundled material: model, grid, flags and a one-line description."""

    model: object
    grid: AngleGrid
    isotropic: bool
    description: str


MATERIALS = {
    "red-satin": Spec(AnisotropicSatin(), AngleGrid.full4d(20.0), False,
                      "red satin, Ashikhmin-Shirley anisotropic Phong nu=200 nv=12, "
                      "seed protocol full 4D 20 deg grid"),
    "red-satin-5deg": Spec(AnisotropicSatin(), satin_fine_grid(), False,
                           "red satin as red-satin, full 4D grid: theta 5 deg, "
                           "phi_i 30 deg, phi_o 10 deg"),
    "matte-paint": Spec(Lambertian(matte_paint_reflectance), AngleGrid.isotropic3d(10.0), True,
                        "yellow-ochre matte paint, Lambertian, isotropic 3D 10 deg grid"),
    "glossy-plastic": Spec(GlossyPlastic(roughness=0.12), AngleGrid.isotropic3d(5.0), True,
                           "blue glossy plastic, AS diffuse + GGX alpha 0.12 clear coat, "
                           "isotropic 3D 5 deg grid"),
    "metal": Spec(Metal(roughness=0.2), AngleGrid.isotropic3d(5.0), True,
                  "gold-like metal, GGX alpha 0.2 with Schlick spectral F0, "
                  "isotropic 3D 5 deg grid"),
}


#: Real measured materials imported through VMSC: name -> (source file candidates, grid step °).
#: The RGL EPFL data are CC0 (tests/data/NOTICE.md, ../shared/data/MANIFEST.md).
IMPORTED = {
    "rgl-satin": (("tests/data/brdf/satin_rosaline_rgb.bsdf",
                   "../shared/data/brdf/rgl_epfl/satin_rosaline_rgb.bsdf"), 5.0),
}


def import_measured(name: str, bands: BandModel | None = None) -> MeasuredBRDF:
    """The imported material ``name`` of :data:`IMPORTED`, converted to ``bands`` by VMSC."""
    from spectral.brdf.importers import load_rgl_bsdf

    candidates, step = IMPORTED[name]
    repo = HERE.parents[1]
    source = next((repo / c for c in candidates if (repo / c).is_file()), None)
    if source is None:
        raise FileNotFoundError(f"{name}: none of the source files {candidates} exists")
    brdf = load_rgl_bsdf(source, bands=bands, grid_step_deg=step)
    brdf.name = name
    brdf.provenance = {**brdf.provenance, "script": "resources/materials/make_materials.py"}
    return brdf


def sample(name: str, bands: BandModel | None = None) -> MeasuredBRDF:
    """The material ``name`` of :data:`MATERIALS` as a MeasuredBRDF (float32 signals)."""
    spec = MATERIALS[name]
    bands = bands or BandModel.default()
    ti, pi, to, po = spec.grid.nodes()
    signals = AnalyticMaterial(spec.model, bands).evaluate(ti, pi, to, po).astype(np.float32)
    return MeasuredBRDF(
        signals=signals, grid=spec.grid, band_wavelengths=bands.wavelengths, H=bands.H,
        band_centers_nm=bands.centers_nm, isotropic=spec.isotropic, reciprocal=True, name=name,
        provenance={"source": "analytic", "script": "resources/materials/make_materials.py",
                    "model": type(spec.model).__name__, "description": spec.description,
                    "band_model": bands.description, "grid": spec.grid.describe()},
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    known = [*MATERIALS, *IMPORTED]
    parser.add_argument("names", nargs="*", help=f"materials (default all): {', '.join(known)}")
    parser.add_argument("--out", type=Path, default=LIBRARY_DIR, help="output directory")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown material(s) {unknown}; known: {', '.join(known)}")
    args.out.mkdir(parents=True, exist_ok=True)
    bands = BandModel.default()
    for name in args.names or known:
        path = args.out / f"{name}.h5"
        brdf = sample(name, bands) if name in MATERIALS else import_measured(name, bands)
        brdf.save(path)
        print(f"{path}: {brdf.grid.describe()}, {path.stat().st_size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
