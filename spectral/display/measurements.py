"""Fit a display profile to spectroradiometer measurements of per-channel drive ramps.

CSV layout (one measured spectrum per row; ``#`` lines are comments)::

    channel,drive,380,385,...,780        <- header: wavelengths in nm
    black,0,0.0011,0.0012,...           <- optional rows with every channel at 0
    0,0.0,...                           <- channel index 0..P-1, drive in [0, 1]
    0,0.25,...
    0,1.0,...                           <- every channel needs a row at drive 1
    white,1,...                         <- optional: all channels at 1 (additivity check)

Fit: black is the mean of the ``black`` rows (or of every drive-0 row); per channel the
black-subtracted ramp spectra D (K, M) are fitted with a rank-1 model D ≈ l pᵀ (first
singular vector: the channel's spectral shape, assumed constant over drive; noise
averages out over the ramp); p is scaled to full drive, negative noise clipped, and
l (normalised so l(0) = 0, l(1) = 1, made non-decreasing by a running maximum) is the
channel's 1D tone LUT on the union of measured drives. With ``white`` rows the profile
is marked additive when the sum of the channels predicts white within 2 % in XYZ.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from spectral.core.colorimetry import spectra_to_XYZ
from spectral.core.errors import SpectralError
from spectral.core.text_io import read_small_text
from spectral.core.wavelengths import WAVELENGTHS, resample
from spectral.display.tone import ToneResponse

ADDITIVITY_TOL = 0.02


def read_ramps_csv(path) -> dict:
    """Parse the CSV layout above -> {"wavelengths", "channel" (list), "drive", "spectra"}."""
    path = Path(path)
    lines = [
        ln
        for ln in read_small_text(path, "measurement file").splitlines()
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    rows = list(csv.reader(lines))
    if len(rows) < 2 or [c.strip().lower() for c in rows[0][:2]] != ["channel", "drive"]:
        raise SpectralError(f"{path}: header must start with 'channel,drive,' then wavelengths")
    try:
        wl = np.array([float(c) for c in rows[0][2:]])
        drive = np.array([float(r[1]) for r in rows[1:]])
        spectra = np.array([[float(c) for c in r[2:]] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise SpectralError(f"{path}: non-numeric or ragged row ({exc})") from exc
    if spectra.ndim != 2 or spectra.shape[1] != wl.size:
        raise SpectralError(f"{path}: rows must have {wl.size} spectral values")
    return {
        "wavelengths": wl,
        "channel": [r[0].strip() for r in rows[1:]],
        "drive": drive,
        "spectra": spectra,
    }


def write_ramps_csv(path, data: dict) -> Path:
    """Write measurements in the CSV layout (inverse of :func:`read_ramps_csv`)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["channel", "drive", *[f"{x:g}" for x in data["wavelengths"]]])
        for ch, d, s in zip(data["channel"], data["drive"], data["spectra"], strict=True):
            w.writerow([ch, f"{d:.6g}", *[f"{x:.9g}" for x in s]])
    return Path(path)


def _channel_fit(drive: np.ndarray, D: np.ndarray, ch: int) -> tuple[np.ndarray, np.ndarray]:
    """Rank-1 fit of one ramp: (full-drive SPD (M,), linear light at each drive (K,))."""
    if not np.any(np.isclose(drive, 1.0)):
        raise SpectralError(f"channel {ch}: no measurement at drive 1 (need full drive)")
    _, _, vt = np.linalg.svd(D, full_matrices=False)
    shape = vt[0] * np.sign(vt[0].sum())
    level = D @ shape
    full = level[np.isclose(drive, 1.0)].mean()
    if full <= 0:
        raise SpectralError(f"channel {ch}: no output at full drive")
    return np.clip(shape * full, 0.0, None), level / full


def _tone_lut(drives: list, levels: list) -> tuple[np.ndarray, np.ndarray]:
    grid = np.unique(np.concatenate([[0.0, 1.0], *drives]).clip(0, 1))
    curves = []
    for d, lvl in zip(drives, levels, strict=True):
        order = np.argsort(d)
        c = np.interp(grid, np.concatenate([[0.0], d[order]]), np.concatenate([[0.0], lvl[order]]))
        c = np.maximum.accumulate(np.clip(c, 0.0, 1.0))
        c[0], c[-1] = 0.0, 1.0
        curves.append(c)
    return grid, np.array(curves)


def fit_profile_fields(
    source,
    *,
    name: str = "measured",
    wiring: dict | None = None,
    channel_names: tuple[str, ...] = (),
    units: str = "W sr-1 m-2 nm-1",
    wavelengths: np.ndarray = WAVELENGTHS,
):
    """The fields of a :class:`DisplayProfile` fitted to ramp measurements (module docstring);
    :func:`spectral.display.profile.fit_profile` builds the profile from them.

    Parameters
    ----------
    source : CSV path, or a dict with "wavelengths" (K,) nm, "channel" (R,) (int index,
        "black" or "white"), "drive" (R,) in [0, 1], "spectra" (R, K).
    wiring : default {"kind": "6-channel"} for 6 channels, {"kind": "rgb"} for 3.
    """
    data = read_ramps_csv(source) if isinstance(source, str | Path) else source
    spectra = resample(
        data["wavelengths"],
        np.asarray(data["spectra"], float),
        wavelengths,
        what="measured spectra",
    )
    chan = np.array([str(c).strip().lower() for c in data["channel"]])
    drive = np.asarray(data["drive"], float)
    indices = sorted({int(c) for c in chan if c.lstrip("-").isdigit()})
    if not indices or indices != list(range(len(indices))):
        raise SpectralError(f"channels must be numbered 0..P-1, got {indices}")
    black_rows = chan == "black"
    if not np.any(black_rows):
        black_rows = np.isin(chan, [str(i) for i in indices]) & np.isclose(drive, 0.0)
    black = spectra[black_rows].mean(axis=0) if np.any(black_rows) else np.zeros(len(wavelengths))
    black = np.clip(black, 0.0, None)
    prims, drives, levels = [], [], []
    for i in indices:
        rows = chan == str(i)
        p, lvl = _channel_fit(drive[rows], spectra[rows] - black, i)
        prims.append(p), drives.append(drive[rows]), levels.append(lvl)
    grid, curves = _tone_lut(drives, levels)
    primaries = np.array(prims)
    additive, note = _additivity(spectra[chan == "white"], black, primaries, wavelengths)
    P = len(indices)
    wiring = wiring or ({"kind": "6-channel"} if P == 6 else {"kind": "rgb"})
    return dict(
        name=name,
        wavelengths=np.asarray(wavelengths, float),
        primaries=primaries,
        black=black,
        tone=ToneResponse("lut", drive=grid, linear=curves),
        wiring=wiring,
        additive=additive,
        channel_names=tuple(channel_names),
        units=units,
        description=f"Fitted to {len(drive)} measured spectra; {note}",
    )


def _additivity(white_rows, black, primaries, wl) -> tuple[bool, str]:
    if len(white_rows) == 0:
        return True, "additivity assumed (no white measurement)"
    measured = spectra_to_XYZ(white_rows.mean(axis=0), wl)
    predicted = spectra_to_XYZ(black + primaries.sum(axis=0), wl)
    err = float(np.abs(measured - predicted).max() / measured[1])
    return err <= ADDITIVITY_TOL, f"additivity error {100 * err:.2f} % of white Y"
