"""Image writers and readers: sRGB PNG, band TIFF, spectral OpenEXR, six-primary signals.

* 8-bit PNG through Pillow.
* Band images: one multi-sample 32-bit float TIFF (H, W, N), band centres (nm) in
  the tifffile JSON description (``centers_nm``).
* Spectral radiance: OpenEXR in the layout of Fichet et al. 2021, "An OpenEXR Layout
  for Spectral Images", JCGT 10(3): one FLOAT channel per wavelength named
  ``S0.<nm with a decimal comma, 6 digits>nm`` (Stokes component 0 = emissive),
  header ``spectralLayoutVersion = "1.0"`` and ``emissiveUnits``; optionally the band
  images of every light group and the data that relights them (:mod:`spectral.io.exr_groups`).
* 16-bit outputs for the six-primary display: a 6-sample uint16 TIFF, and RGB PNGs
  written by a small zlib PNG encoder (Pillow cannot write 16-bit RGB PNGs).
"""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.io import exr_groups
from spectral.render.light_groups import SpectralGroups

SPECTRAL_LAYOUT_VERSION = "1.0"
_EXR_CHANNEL = re.compile(r"^S0\.(\d+),(\d+)nm$")


def _image(a, channels: int | None, what: str, dtype=None) -> np.ndarray:
    arr = np.asarray(a) if dtype is None else np.asarray(a, dtype=dtype)
    if arr.ndim != 3 or (channels is not None and arr.shape[2] != channels):
        want = f"(H, W, {channels})" if channels else "(H, W, N)"
        raise SpectralError(f"{what} must be {want}, got shape {arr.shape}")
    return arr


def refuse_non_finite(arr: np.ndarray, what: str, path) -> np.ndarray:
    """The last guard before an output file: NaN or inf never reaches a written image.

    A non-finite value here means a defect upstream (a reader or kernel let one through):
    the file is refused, with the count, rather than written with holes that look like data.
    """
    bad = ~np.isfinite(arr)
    if bad.any():
        pixels = int(bad.reshape(bad.shape[0], bad.shape[1], -1).any(axis=2).sum()) \
            if bad.ndim >= 2 else int(bad.sum())
        raise SpectralError(f"{path}: not written: {what} has {int(bad.sum())} NaN/inf values "
                            f"in {pixels} pixels (a defect upstream: please report it)")
    return arr


def write_png(path, rgb8: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 image as PNG."""
    from PIL import Image

    arr = _image(rgb8, 3, "rgb8")
    if arr.dtype != np.uint8:
        raise SpectralError(f"rgb8 must be uint8, got {arr.dtype}")
    Image.fromarray(np.ascontiguousarray(arr), "RGB").save(path)
    return Path(path)


def read_png(path) -> np.ndarray:
    """Read an 8-bit PNG as (H, W, 3) uint8."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def write_band_tiff(path, bands: np.ndarray, centers_nm) -> Path:
    """Write a band image (H, W, N) as a 32-bit float TIFF with N samples per pixel.

    The band centres (nm, (N,)) are stored as ``centers_nm`` in the JSON image description.
    """
    import tifffile

    arr = refuse_non_finite(_image(bands, None, "bands", np.float32), "the band image", path)
    centers = [float(x) for x in np.asarray(centers_nm, float).ravel()]
    if len(centers) != arr.shape[2]:
        raise SpectralError(f"{arr.shape[2]} bands but {len(centers)} band centres")
    tifffile.imwrite(
        path,
        arr,
        photometric="minisblack",
        planarconfig="contig",
        metadata={"axes": "YXS", "centers_nm": centers},
        compression="zlib",
    )
    return Path(path)


def read_band_tiff(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a band TIFF of :func:`write_band_tiff` -> (bands (H, W, N) float32, centers (N,) nm)."""
    import tifffile

    with tifffile.TiffFile(path) as tif:
        data = tif.asarray()
        meta = tif.shaped_metadata[0] if tif.shaped_metadata else {}
    if "centers_nm" not in meta:
        raise SpectralError(f"{path}: no 'centers_nm' in the TIFF description: not a band image")
    if data.ndim == 2:
        data = data[..., None]
    return data.astype(np.float32, copy=False), np.asarray(meta["centers_nm"], float)


def exr_channel_name(wavelength_nm: float) -> str:
    """Channel name of Fichet et al. 2021 for an emissive wavelength, e.g. ``S0.550,000000nm``."""
    return "S0." + f"{float(wavelength_nm):.6f}".replace(".", ",") + "nm"


def write_spectral_exr(path, v: np.ndarray, wavelengths, units: str = "W.m^-2.sr^-1.nm^-1",
                       groups: SpectralGroups | None = None) -> Path:
    """Write spectral radiance v (H, W, M) as a spectral OpenEXR (FLOAT channels, ZIP).

    ``groups``: also write each light group's band images and the relight data
    (:mod:`spectral.io.exr_groups`; read back with :func:`read_spectral_exr_groups`). They
    must be on the same grid and of the same size as ``v``.
    """
    import OpenEXR

    arr = refuse_non_finite(_image(v, None, "spectral image", np.float32), "the spectral image",
                            path)
    wl = np.asarray(wavelengths, float).ravel()
    if wl.size != arr.shape[2]:
        raise SpectralError(f"{arr.shape[2]} spectral channels but {wl.size} wavelengths")
    names = [exr_channel_name(w) for w in wl]
    if len(set(names)) != len(names):
        raise SpectralError("wavelengths must be distinct at 1e-6 nm")
    channels = {n: np.ascontiguousarray(arr[..., i]) for i, n in enumerate(names)}
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "spectralLayoutVersion": SPECTRAL_LAYOUT_VERSION,
        "emissiveUnits": units,
    }
    if groups is not None:
        more_channels, more_header = exr_groups.groups_layout(groups, arr.shape[:2], wl)
        for name, channel in more_channels.items():
            refuse_non_finite(channel, f"light-group channel {name}", path)
        channels.update(more_channels)
        header.update(more_header)
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))
    return Path(path)


def exr_channel_wavelength(name: str) -> float | None:
    """Wavelength (nm) of an emissive channel name of Fichet et al. 2021, else None.

    >>> exr_channel_wavelength("S0.550,000000nm"), exr_channel_wavelength("R")
    (550.0, None)
    """
    m = _EXR_CHANNEL.match(name)
    return float(f"{m.group(1)}.{m.group(2)}") if m else None


def read_exr(path, header_only: bool = False) -> tuple[dict, dict]:
    """(header, {channel name: pixels}) of an OpenEXR file; ``header_only``: no pixels read.

    Library failures (not an EXR, truncated, corrupt) become a one-line :class:`SpectralError`.
    """
    import OpenEXR

    try:
        with OpenEXR.File(str(path), header_only=header_only) as f:
            header = dict(f.header())  # the binding clears its dicts on close
            channels = {} if header_only else {k: np.asarray(c.pixels) for k, c in f.channels().items()}
    except Exception as exc:  # the binding raises a bare RuntimeError/OSError/ValueError
        raise SpectralError(f"{path}: cannot read as OpenEXR (truncated or not an EXR?): {exc}") from exc
    return header, channels


def spectral_exr_channels(header: dict, names, path) -> list[tuple[float, str]]:
    """(wavelength nm, channel name) of the emissive channels, sorted by wavelength (checked:
    the ``spectralLayoutVersion`` attribute and at least one ``S0.<λ>nm`` channel)."""
    names = sorted(names)
    if "spectralLayoutVersion" not in header:
        raise SpectralError(f"{path}: no 'spectralLayoutVersion' attribute: not a spectral EXR")
    found = sorted((w, n) for n in names if (w := exr_channel_wavelength(n)) is not None)
    if not found:
        raise SpectralError(f"{path}: no emissive spectral channels 'S0.<λ>nm' among {names[:8]}")
    return found


def read_spectral_exr(path) -> tuple[np.ndarray, np.ndarray]:
    """Read the emissive spectral channels of an EXR -> (v (H, W, M) float32, wavelengths (M,) nm).

    Channels are sorted by wavelength; other channels (RGB previews, polarised S1–S3, light
    group bands) are ignored.
    """
    return _spectral_channels(path, *read_exr(path))


def read_spectral_exr_groups(path) -> SpectralGroups:
    """The light groups of an EXR written with ``groups=``: band images and relight data.

    ``.spectral_radiance()`` of the result reproduces :func:`read_spectral_exr`'s image
    (float32 rounding). Raises :class:`SpectralError` (a ``ValueError``), one line naming the
    file, the attribute, field or channel and what was expected.
    """
    header, channels = read_exr(path)
    _, wl = _spectral_channels(path, header, channels)
    return exr_groups.groups_from_exr(path, header, channels, wl)


def _spectral_channels(path, header: dict, channels: dict) -> tuple[np.ndarray, np.ndarray]:
    found = spectral_exr_channels(header, channels, path)
    v = np.stack([channels[n] for _, n in found], axis=-1).astype(np.float32, copy=False)
    return v, np.array([w for w, _ in found])


def _to_uint16(a: np.ndarray, channels: int, what: str) -> np.ndarray:
    arr = _image(a, channels, what, np.float64)
    if not np.all(np.isfinite(arr)):
        raise SpectralError(f"{what} must be finite")
    return np.round(np.clip(arr, 0.0, 1.0) * 65535.0).astype(np.uint16)


def write_signals_tiff(path, signals: np.ndarray) -> Path:
    """Write six-primary display signals (H, W, 6) in [0, 1] as a 16-bit 6-sample TIFF (clipped)."""
    import tifffile

    data = _to_uint16(signals, 6, "signals")
    tifffile.imwrite(
        path,
        data,
        photometric="minisblack",
        planarconfig="contig",
        metadata={"axes": "YXS"},
        compression="zlib",
    )
    return Path(path)


def read_signals_tiff(path) -> np.ndarray:
    """Read a 6-sample signal TIFF -> (H, W, 6) float64 in [0, 1]."""
    import tifffile

    data = tifffile.imread(path)
    return _image(data, 6, f"{path}").astype(float) / 65535.0


def _png_chunk(tag: bytes, data: bytes) -> bytes:
    body = tag + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def write_rgb16_png(path, rgb: np.ndarray) -> Path:
    """Write (H, W, 3) values in [0, 1] as a 16-bit RGB PNG (clipped, rounded to 1/65535)."""
    data = _to_uint16(rgb, 3, "rgb")
    h, w, _ = data.shape
    rows = data.astype(">u2").reshape(h, w * 6 // 2).view(np.uint8).reshape(h, w * 6)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows], axis=1)  # filter type 0 per row
    ihdr = struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0)
    png = (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", ihdr)
        + _png_chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + _png_chunk(b"IEND", b"")
    )
    Path(path).write_bytes(png)
    return Path(path)


def read_rgb16_png(path) -> np.ndarray:
    """Read a 16-bit RGB PNG written by :func:`write_rgb16_png` -> (H, W, 3) uint16.

    Only the unfiltered, non-interlaced layout this module writes is supported.
    """
    buf = Path(path).read_bytes()
    if buf[:8] != b"\x89PNG\r\n\x1a\n":
        raise SpectralError(f"{path}: not a PNG file")
    pos, ihdr, idat = 8, None, b""
    while pos < len(buf):
        (n,) = struct.unpack(">I", buf[pos : pos + 4])
        tag, data = buf[pos + 4 : pos + 8], buf[pos + 8 : pos + 8 + n]
        ihdr = data if tag == b"IHDR" else ihdr
        idat += data if tag == b"IDAT" else b""
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", ihdr)
    if (depth, ctype, interlace) != (16, 2, 0):
        raise SpectralError(
            f"{path}: expected 16-bit RGB non-interlaced, got depth {depth} type {ctype}"
        )
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * 6)
    if np.any(raw[:, 0] != 0):
        raise SpectralError(f"{path}: filtered PNG rows are not supported by this reader")
    return raw[:, 1:].copy().view(">u2").reshape(h, w, 3).astype(np.uint16)
