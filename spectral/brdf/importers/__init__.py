"""Importers of BRDFs measured by other devices, converted to our band model by VMSC.

``load_rgl_bsdf`` reads RGL EPFL / Mitsuba ``.bsdf`` tensor files, ``load_mbsdf`` NVIDIA
MDL ``.mbsdf`` files; :func:`import_brdf` picks one from the file suffix (:data:`IMPORTERS`).
Each returns a :class:`spectral.MeasuredBRDF` on an isotropic 3D grid, or raises
:class:`spectral.SpectralError` naming the file and what is wrong with it.
"""

from __future__ import annotations

from pathlib import Path

from spectral.brdf.importers.mbsdf import load_mbsdf
from spectral.brdf.importers.rgl_bsdf import load_rgl_bsdf
from spectral.core.errors import SpectralError

#: file suffix -> importer(path, bands=None) -> MeasuredBRDF
IMPORTERS = {".bsdf": load_rgl_bsdf, ".mbsdf": load_mbsdf}


def import_brdf(path, bands=None):
    """Import a foreign BRDF file by its suffix (a key of :data:`IMPORTERS`)."""
    importer = IMPORTERS.get(Path(path).suffix.lower())
    if importer is None:
        raise SpectralError(f"{path}: unknown BRDF file type; expected one of {sorted(IMPORTERS)}")
    return importer(path, bands=bands)


__all__ = ["IMPORTERS", "import_brdf", "load_mbsdf", "load_rgl_bsdf"]
