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
#: largest θ node of the imported grid (deg): the tensors cover the hemisphere
THETA_MAX_DEG = 85.0


def load_rgl_bsdf(path, bands=None, grid_step_deg: float | None = None):
    """Import an isotropic RGB RGL ``.bsdf`` file as a MeasuredBRDF in ``bands``.

    Parameters
    ----------
    path : the .bsdf tensor file.
    bands : target band model (None: ``BandModel.default()``; a BandModel; a JSON path).
    grid_step_deg : None (default): the adaptive half/difference grid of the file's lobe;
        a step (degrees): the regular isotropic grid θi, θo (0..85°), dphi (0..180°).
    """
    path = Path(path)
    fields = read_tensor_file(path)
    _check(fields, path)
    model = RGLBRDF(fields)
    evaluate = partial(_eval, model)
    if grid_step_deg is None:
        grid, rgb = adaptive_grid.tabulate(evaluate)
    else:
        grid = AngleGrid.isotropic3d(grid_step_deg,
                                     THETA_MAX_DEG - (THETA_MAX_DEG % grid_step_deg))
        rgb = evaluate(*grid.nodes())
    if not np.all(np.isfinite(rgb)):
        raise SpectralError(f"{path}: the tensor evaluates to NaN/inf (corrupt tables)")
    description = bytes(fields.get("description", b"")).decode("utf-8", "replace")
    provenance = {"source_file": path.name, "source_sha256": file_digest(path),
                  "source_format": "RGL EPFL tensor file (Mitsuba measured, RGB)",
                  "description": description, "importer": "spectral.importers.load_rgl_bsdf",
                  "grid_step_deg": grid_step_deg, "grid": grid.rule or "regular"}
    return brdf_from_rgb(rgb, grid, target_bands(bands), path.stem, provenance)


def _eval(model: RGLBRDF, ti, pi, to, po) -> np.ndarray:
    """Mitsuba's value (our c, RGB) at our angles."""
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
