"""NVIDIA MDL measured BSDF files (``.mbsdf``, "NVIDIA ARC MBSDF V1").

Layout (MDL SDK, src/io/scene/bsdf_measurement/): the header line
``NVIDIA ARC MBSDF V1\\n``, optional metadata lines, then a block marker
``MBSDF_DATA=\\n`` or ``MBSDF_DATA_REFLECTION=\\n`` (a ``MBSDF_DATA_TRANSMISSION=\\n`` block
is ignored: we render reflection only), followed by uint32 type (0 scalar, 1 RGB),
uint32 res_θ, uint32 res_φ and float32 values indexed
``[θ_in][θ_out][φ][channel]`` (little endian). The table is isotropic: φ = |φo − φi| in
[0, π]. Values are the BRDF f (sr⁻¹); sample k stands for the cell
[k, k+1] · (90°/res_θ) (the SDK's CUDA lookup is cell-centred), so nodes are placed at cell
centres. Scalar tables are spectrally flat: c = v cos θi · (white signal of each band).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from spectral.brdf.grid import AngleGrid
from spectral.brdf.importers.rgb_source import brdf_from_rgb, file_digest, target_bands
from spectral.core.errors import SpectralError

MAGIC = b"NVIDIA ARC MBSDF V1\n"
REFLECTION_MARKERS = (b"MBSDF_DATA=\n", b"MBSDF_DATA_REFLECTION=\n")
TYPES = {0: 1, 1: 3}   # type code -> channels


def read_mbsdf(path) -> tuple[np.ndarray, int]:
    """The reflection table (res_θ, res_θ, res_φ, channels) float64 and its channel count."""
    path = Path(path)
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise SpectralError(f"{path}: not an MBSDF file: bad magic {data[:len(MAGIC)]!r}, "
                            f"expected {MAGIC!r}")
    start = _block(data, path)
    try:
        kind, n_theta, n_phi = struct.unpack_from("<III", data, start)
    except struct.error as exc:
        raise SpectralError(f"{path}: MBSDF block header truncated") from exc
    if kind not in TYPES:
        raise SpectralError(f"{path}: MBSDF data type {kind}, expected 0 (scalar) or 1 (RGB)")
    if not (1 <= n_theta <= 4096 and 1 <= n_phi <= 4096):
        raise SpectralError(f"{path}: MBSDF resolution {n_theta} × {n_phi} out of range")
    channels = TYPES[kind]
    count = n_theta * n_theta * n_phi * channels
    if start + 12 + 4 * count > len(data):
        raise SpectralError(f"{path}: MBSDF data truncated: need {count} floats, "
                            f"file has {(len(data) - start - 12) // 4}")
    values = np.frombuffer(data, "<f4", count, start + 12).astype(float)
    # small negative RGB values are legitimate (saturated colours outside the sRGB gamut)
    if not np.all(np.isfinite(values)):
        raise SpectralError(f"{path}: MBSDF values must be finite (found NaN/inf)")
    return values.reshape(n_theta, n_theta, n_phi, channels), channels


def _block(data: bytes, path: Path) -> int:
    for marker in REFLECTION_MARKERS:
        i = data.find(marker, len(MAGIC))
        if i >= 0:
            return i + len(marker)
    raise SpectralError(f"{path}: MBSDF file has no reflection data block")


def load_mbsdf(path, bands=None):
    """Import an ``.mbsdf`` reflection table as a MeasuredBRDF in ``bands`` (VMSC for RGB)."""
    path = Path(path)
    table, channels = read_mbsdf(path)
    n_theta, n_phi = table.shape[0], table.shape[2]
    theta = (np.arange(n_theta) + 0.5) * (0.5 * np.pi / n_theta)
    dphi = (np.arange(n_phi) + 0.5) * (np.pi / n_phi)
    grid = AngleGrid("isotropic3d", {"theta_i": theta, "theta_o": theta, "dphi": dphi})
    c_src = table * np.cos(theta)[:, None, None, None]      # include cos θi (DESIGN.md)
    provenance = {"source_file": path.name, "source_sha256": file_digest(path),
                  "source_format": f"NVIDIA MBSDF V1 ({'RGB' if channels == 3 else 'scalar'})",
                  "importer": "spectral.importers.load_mbsdf"}
    return brdf_from_rgb(c_src, grid, target_bands(bands), path.stem, provenance,
                         grey=channels == 1)
