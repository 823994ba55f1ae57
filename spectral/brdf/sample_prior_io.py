"""The optional ``/sample_prior`` group of a material file (docs/formats.md).

Datasets ``wavelengths`` (K,) nm, ``spectra`` (P, K) radiance factors β = π f, ``angles``
(P, 4) rad, ``variance`` (K,); attributes ``generic`` (prior name), ``mix`` (0–1) and
``provenance`` (JSON). A file without the group has no sample prior (format 1.0 readers
ignore it); a damaged group is refused with the file, field and expectation.
"""

from __future__ import annotations

import json
from pathlib import Path

from spectral.brdf import h5_checks as h5
from spectral.core.errors import SpectralError

GROUP = "sample_prior"
_DATASETS = ("wavelengths", "spectra", "angles", "variance")


def write_group(f, prior, provenance: dict | None = None) -> None:
    """Write (replacing) ``/sample_prior`` of an open h5py file."""
    import numpy as np

    if GROUP in f:
        del f[GROUP]
    g = f.create_group(GROUP)
    for key in _DATASETS:
        g.create_dataset(key, data=np.asarray(getattr(prior, key), float))
    g.attrs["generic"] = str(prior.generic)
    g.attrs["mix"] = float(prior.mix)
    g.attrs["units"] = "radiance factor (pi sr * BRDF), rad, nm"
    g.attrs["provenance"] = json.dumps(provenance or {}, sort_keys=True, default=str)


def read_group(f, path: Path):
    """The :class:`SamplePrior` of an open file, or None when it has no ``/sample_prior``."""
    import h5py

    from spectral.estimation.sample_prior import SamplePrior

    if GROUP not in f:
        return None
    g = f[GROUP]
    if not isinstance(g, h5py.Group):
        raise SpectralError(f"{path}: /{GROUP} is a {type(g).__name__}, expected a group")
    arrays = {k: h5.dataset(g, k, path, floats_only=True) for k in _DATASETS}
    try:
        return SamplePrior(**arrays, generic=h5.attr_text(g.attrs, "generic", path),
                           mix=h5.attr_number(g.attrs, "mix", path))
    except SpectralError as exc:
        raise SpectralError(f"{path}: /{GROUP}: {exc}") from exc


def write_sample_prior(path, prior, provenance: dict | None = None) -> None:
    """Add (or replace) the sample prior of the material file ``path`` in place."""
    import h5py

    with h5py.File(path, "a") as f:
        write_group(f, prior, provenance)


def read_sample_prior(path):
    """The sample prior of a material file (None when it has none)."""
    import h5py

    with h5py.File(path, "r") as f:
        return read_group(f, Path(path))
