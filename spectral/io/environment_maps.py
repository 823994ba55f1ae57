"""Readers of lat-long HDR environment maps: OpenEXR (RGB) and Radiance RGBE (``.hdr``).

``read_environment(path)`` returns linear RGB radiance (H, W, 3) float32, checked: a
lat-long map (W = 2 H), at most :data:`MAX_PIXELS`, finite and non-negative. Spectral
EXRs (Fichet et al. 2021 layout) are refused here with a message: they are read and
split into components by :func:`spectral.io.spectral_environment.load_environment`,
which reads RGB maps through this module too.

The RGBE reader is our own (no maintained reader is installed: imageio and OpenCV are
not dependencies): the format of Ward's ``Real Pixels`` (Graphics Gems II, 1991) as
Radiance writes it, flat or with the new run-length encoding, ``-Y H +X W`` orientation.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError

#: Largest map read (pixels): 8192 × 4096.
MAX_PIXELS = 8192 * 4096
SUFFIXES = (".exr", ".hdr", ".pic", ".rgbe")


def read_environment(path) -> np.ndarray:
    """Linear RGB radiance (H, W, 3) float32 of a lat-long ``.exr`` or ``.hdr`` file (checked)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise SpectralError(f"{p}: environment maps are {', '.join(SUFFIXES)} files, got {suffix!r}")
    if not p.is_file():
        raise SpectralError(f"{p}: no such file")
    rgb = read_exr_rgb(p) if suffix == ".exr" else read_rgbe(p)
    return check_environment(rgb, str(p))


def check_environment(rgb: np.ndarray, what: str = "environment map") -> np.ndarray:
    """``rgb`` (H, W, 3) as float32 if lat-long (W = 2 H), small enough, finite and ≥ 0."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise SpectralError(f"{what}: expected (H, W, 3) RGB, got shape {rgb.shape}")
    h, w = rgb.shape[:2]
    check_size(h, w, what)
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    if not np.all(np.isfinite(rgb)):
        raise SpectralError(f"{what}: non-finite values (NaN or inf)")
    if np.any(rgb < 0):
        raise SpectralError(f"{what}: negative radiance (min {float(rgb.min()):g})")
    return rgb


def check_size(h: int, w: int, what: str) -> None:
    """Raise unless h × w is a lat-long map (w = 2 h) of at most :data:`MAX_PIXELS` pixels."""
    if h < 1 or w != 2 * h:
        raise SpectralError(f"{what}: a lat-long map has width = 2 × height, got {w} × {h}")
    if h * w > MAX_PIXELS:
        raise SpectralError(f"{what}: {w} × {h} is more than {MAX_PIXELS} pixels")


# ---------------------------------------------------------------------- OpenEXR
def read_exr_rgb(path) -> np.ndarray:
    """(H, W, 3) float32 of the R, G, B channels of an EXR (interleaved ``RGB`` or separate)."""
    from spectral.io.images import read_exr

    header, channels = read_exr(path)
    if "spectralLayoutVersion" in header:
        raise SpectralError(f"{path}: a spectral EXR, not RGB (R, G, B channels): read it with "
                            "spectral.io.spectral_environment.load_environment")
    if "RGB" in channels:
        return channels["RGB"].astype(np.float32)
    if "RGBA" in channels:
        return channels["RGBA"][..., :3].astype(np.float32)
    missing = [c for c in "RGB" if c not in channels]
    if missing:
        raise SpectralError(f"{path}: no {', '.join(missing)} channel(s); has {sorted(channels)}")
    return np.stack([channels[c] for c in "RGB"], axis=-1).astype(np.float32)


def write_exr_rgb(path, rgb: np.ndarray) -> Path:
    """Write (H, W, 3) linear RGB as a 32-bit FLOAT, ZIP-compressed OpenEXR (R, G, B channels)."""
    import OpenEXR

    from spectral.io.images import refuse_non_finite

    arr = refuse_non_finite(np.ascontiguousarray(rgb, dtype=np.float32), "the RGB image", path)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": arr}) as f:
        f.write(str(path))
    return Path(path)


# ---------------------------------------------------------------------- RGBE
_RESOLUTION = re.compile(rb"^-Y (\d+) \+X (\d+)$")


def read_rgbe(path) -> np.ndarray:
    """(H, W, 3) float32 of a Radiance RGBE file (``-Y H +X W``; flat or new RLE scanlines)."""
    data = Path(path).read_bytes()
    body, h, w = _rgbe_header(data, path)
    rgbe = np.empty((h, w, 4), np.uint8)
    pos = 0
    for y in range(h):
        pos = _scanline(body, pos, rgbe[y], path)
    return rgbe_to_float(rgbe)


def _rgbe_header(data: bytes, path) -> tuple[bytes, int, int]:
    if not data.startswith((b"#?RADIANCE", b"#?RGBE")):
        raise SpectralError(f"{path}: not a Radiance RGBE file (no '#?RADIANCE' line)")
    end = data.find(b"\n\n")
    if end < 0:
        raise SpectralError(f"{path}: RGBE header has no blank line")
    header = data[:end].split(b"\n")
    fmt = [line for line in header if line.startswith(b"FORMAT=")]
    if fmt and fmt[0].strip() != b"FORMAT=32-bit_rle_rgbe":
        raise SpectralError(f"{path}: only 32-bit_rle_rgbe is read, got {fmt[0].decode(errors='replace')}")
    nl = data.find(b"\n", end + 2)
    match = _RESOLUTION.match(data[end + 2:nl if nl >= 0 else len(data)].strip())
    if match is None:
        raise SpectralError(f"{path}: RGBE resolution line must be '-Y <H> +X <W>'")
    h, w = int(match.group(1)), int(match.group(2))
    check_size(h, w, str(path))
    return data[nl + 1:], h, w


def _scanline(body: bytes, pos: int, out: np.ndarray, path) -> int:
    """Decode one scanline into ``out`` (W, 4) from ``body[pos:]``; the new position."""
    w = out.shape[0]
    head = body[pos:pos + 4]
    if len(head) < 4:
        raise SpectralError(f"{path}: RGBE data ends early")
    if not (8 <= w < 0x8000 and head[0] == 2 and head[1] == 2 and not head[2] & 0x80):
        flat = np.frombuffer(body, np.uint8, 4 * w, pos) if len(body) >= pos + 4 * w else None
        if flat is None:
            raise SpectralError(f"{path}: RGBE data ends early")
        out[:] = flat.reshape(w, 4)
        return pos + 4 * w
    if (head[2] << 8 | head[3]) != w:
        raise SpectralError(f"{path}: RGBE scanline width {head[2] << 8 | head[3]}, expected {w}")
    pos += 4
    for c in range(4):
        x = 0
        while x < w:
            if pos >= len(body):
                raise SpectralError(f"{path}: RGBE data ends early")
            n = body[pos]
            run = n > 128
            n = n - 128 if run else n
            if n == 0 or x + n > w:
                raise SpectralError(f"{path}: bad RGBE run length")
            if run:
                out[x:x + n, c] = body[pos + 1]
                pos += 2
            else:
                chunk = body[pos + 1:pos + 1 + n]
                if len(chunk) < n:
                    raise SpectralError(f"{path}: RGBE data ends early")
                out[x:x + n, c] = np.frombuffer(chunk, np.uint8)
                pos += 1 + n
            x += n
    return pos


def rgbe_to_float(rgbe: np.ndarray) -> np.ndarray:
    """(..., 4) uint8 RGBE -> (..., 3) float32: (m + ½) 2^(e − 136), 0 where e = 0 (Ward 1991)."""
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
    return ((rgbe[..., :3].astype(np.float64) + 0.5) * scale[..., None]).astype(np.float32)


def float_to_rgbe(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) float ≥ 0 -> (..., 4) uint8 RGBE (the shared exponent of the largest channel)."""
    rgb = np.asarray(rgb, dtype=np.float64)
    peak = rgb.max(axis=-1)
    mant, exp = np.frexp(peak)
    keep = peak > 1e-32
    scale = np.where(keep, mant * 256.0 / np.where(keep, peak, 1.0), 0.0)
    out = np.zeros(rgb.shape[:-1] + (4,), np.uint8)
    out[..., :3] = np.clip(rgb * scale[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(keep, exp + 128, 0).astype(np.uint8)
    return out


def write_rgbe(path, rgb: np.ndarray, rle: bool = True) -> Path:
    """Write (H, W, 3) as Radiance RGBE; ``rle``: new run-length scanlines (literal runs only)."""
    rgbe = float_to_rgbe(rgb)
    h, w = rgbe.shape[:2]
    parts = [b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", f"-Y {h} +X {w}\n".encode()]
    for row in rgbe:
        if not (rle and 8 <= w < 0x8000):
            parts.append(row.tobytes())
            continue
        parts.append(bytes([2, 2, w >> 8, w & 0xFF]))
        for c in range(4):
            for x in range(0, w, 128):
                chunk = row[x:x + 128, c]
                parts.append(bytes([len(chunk)]) + chunk.tobytes())
    Path(path).write_bytes(b"".join(parts))
    return Path(path)
