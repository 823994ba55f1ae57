"""RGL EPFL material database ``.bsdf`` files (Mitsuba ``measured`` plugin, RGB variant).

The tensor (Dupuy & Jakob 2018 adaptive parameterisation) is evaluated exactly as
Mitsuba does (:mod:`spectral.importers.rgl_warp`) at the nodes of a grid, then converted
to the target band model by VMSC (:mod:`spectral.importers.rgb_source`). Mitsuba's value
is f cos θ(light), which is our c for i = light and o = viewer.

The grid is adaptive by default: a half/difference grid whose θh nodes resolve the
material's own specular lobe (:mod:`spectral.brdf.adaptive_grid`); a ``grid_step_deg``
asks for the regular isotropic grid of that step instead.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from spectral.brdf import adaptive_grid
from spectral.brdf.angles import angles_to_direction
from spectral.brdf.grid import AngleGrid
from spectral.brdf.importers.rgb_source import brdf_from_rgb, file_digest, target_bands
from spectral.brdf.importers.rgl_warp import RGLBRDF
from spectral.brdf.importers.tensor_file import read_tensor_file
from spectral.core.errors import SpectralError

REQUIRED = {"theta_i": 1, "phi_i": 1, "ndf": 2, "sigma": 2, "vndf": 4, "rgb": 5, "jacobian": 1}
#: largest θ node of the imported grid (deg): the tensors cover the hemisphere, so the
#: table reaches the horizon from the data (no extrapolation, spectral.brdf.grazing)
THETA_MAX_DEG = 90.0
#: the tensor is sampled at most this high (deg): at exactly 90° its projected-area term
#: σ(θ) is 0 (a node at 90° holds the data's limit, read just above the horizon)
THETA_SAMPLE_MAX_DEG = 89.99
#: from here to θmax the θ nodes are 1° apart: the tensor's c = f cos θi is strongly convex
#: there (satin, θo = 0: 0.0101 at 85°, 0.0063 at 87°, 0.0046 at 90°)
TAIL_FROM_DEG = 85.0


def load_rgl_bsdf(path, bands=None, grid_step_deg: float | None = None,
                  theta_max_deg: float = THETA_MAX_DEG):
    """Import an isotropic RGB RGL ``.bsdf`` file as a MeasuredBRDF in ``bands``.

    Parameters
    ----------
    path : the .bsdf tensor file.
    bands : target band model (None: ``BandModel.default()``; a BandModel; a JSON path).
    grid_step_deg : None (default): the adaptive half/difference grid of the file's lobe
        (it covers the hemisphere); a step (degrees): the regular isotropic grid θi, θo (to
        85°, then 1° to ``theta_max_deg``) and dphi (0..180°).
    theta_max_deg : last θ node of the regular grid (deg, ≤ 90; 85 was the cut before
        issue 15, kept for the before/after figures of bench.accuracy.grazing_compare).
    """
    path = Path(path)
    fields = read_tensor_file(path)
    _check(fields, path)
    model = RGLBRDF(fields)
    if not 0 < theta_max_deg <= 90:
        raise SpectralError(f"{path}: θ max {theta_max_deg}°: expected 0 < θ max ≤ 90")
    evaluate = partial(_eval, model)
    if grid_step_deg is None:
        grid, rgb = adaptive_grid.tabulate(evaluate)
    else:
        grid = _grid(grid_step_deg, theta_max_deg, path)
        rgb = evaluate(*grid.nodes())
    if not np.all(np.isfinite(rgb)):
        raise SpectralError(f"{path}: the tensor evaluates to NaN/inf (corrupt tables)")
    description = bytes(fields.get("description", b"")).decode("utf-8", "replace")
    provenance = {"source_file": path.name, "source_sha256": file_digest(path),
                  "source_format": "RGL EPFL tensor file (Mitsuba measured, RGB)",
                  "description": description, "importer": "spectral.importers.load_rgl_bsdf",
                  "grid_step_deg": grid_step_deg, "grid": grid.rule or "regular",
                  "theta_max_deg": float(theta_max_deg)}
    return brdf_from_rgb(rgb, grid, target_bands(bands), path.stem, provenance)


def _grid(step_deg: float, theta_max_deg: float, path: Path) -> AngleGrid:
    """Isotropic grid: θ every ``step_deg`` to 85°, then every 1° to θmax; dphi 0..180°."""
    if not 0 < step_deg <= 90 or not 0 < theta_max_deg <= 90:
        raise SpectralError(f"{path}: grid step {step_deg}° / θ max {theta_max_deg}°: "
                            f"expected 0 < step ≤ 90 and 0 < θ max ≤ 90")
    theta = np.arange(0.0, min(theta_max_deg, TAIL_FROM_DEG) + 1e-9, step_deg)
    if theta_max_deg > TAIL_FROM_DEG:  # the data's fall towards the horizon, 1° apart
        start = theta[-1] + 1.0 if theta[-1] >= TAIL_FROM_DEG else TAIL_FROM_DEG
        theta = np.concatenate([theta, np.arange(start, theta_max_deg + 1e-9, 1.0)])
    dphi = np.arange(0.0, 180.0 + 1e-9, step_deg)
    return AngleGrid("isotropic3d", {"theta_i": np.radians(theta), "theta_o": np.radians(theta),
                                     "dphi": np.radians(dphi)})


def _eval(model: RGLBRDF, ti, pi, to, po) -> np.ndarray:
    """Mitsuba's value (our c, RGB) at our angles, θ read at most at THETA_SAMPLE_MAX_DEG."""
    ti, to = (np.minimum(a, np.radians(THETA_SAMPLE_MAX_DEG)) for a in (ti, to))
    # Mitsuba: wi = towards the viewer (our o), wo = towards the light (our i)
    return model.eval(angles_to_direction(to, po), angles_to_direction(ti, pi))



def _check(fields: dict, path: Path) -> None:
    for name, ndim in REQUIRED.items():
        if name not in fields:
            raise SpectralError(f"{path}: tensor file has no field {name!r} "
                                f"(spectral-only files are not supported; need 'rgb')")
        if fields[name].ndim != ndim:
            raise SpectralError(f"{path}: field {name!r} has {fields[name].ndim} dims, "
                                f"expected {ndim}")
    n_phi, n_theta = fields["phi_i"].size, fields["theta_i"].size
    if n_phi > 2:
        raise SpectralError(f"{path}: anisotropic tensor ({n_phi} φi nodes) not supported yet")
    for name in ("vndf", "rgb"):
        if fields[name].shape[:2] != (n_phi, n_theta):
            raise SpectralError(f"{path}: field {name!r} shape {fields[name].shape} does not "
                                f"match ({n_phi}, {n_theta}) incidence nodes")
    if fields["rgb"].shape[2] != 3:
        raise SpectralError(f"{path}: 'rgb' has {fields['rgb'].shape[2]} channels, expected 3")
    for name in REQUIRED:
        if fields[name].dtype.kind == "f" and not np.all(np.isfinite(fields[name])):
            raise SpectralError(f"{path}: field {name!r} contains NaN/inf")
