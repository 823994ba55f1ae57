"""Band models: the system sensitivity H (N × M) of an N-band camera, and its noise.

``H[i, :]`` = lamp SPD × filter transmittance × sensor QE × optics for band i, times
the band's exposure, so that a sample of spectral reflectance f (M,) gives the
dark-subtracted, full-scale-normalised signal ``c = H @ f`` (N,) (DESIGN.md).

Scaling convention: unless said otherwise, every band's exposure is set so that a
perfect white diffuser (f = 1) gives ``WHITE_SIGNAL`` = 0.5 of full scale in that
band ("mid-scale"), as a rig operator sets one exposure time per filter. The
identity model (a spectroradiometer) is not scaled: c = f.

Filter model (:func:`bandpass_transmittance`): a Butterworth-like flat-top band-pass
T(λ) = T_peak / (1 + |2 (λ − c) / FWHM|^(2 n)) + blocking, with n = 2.8 and
T_peak = 0.55, the values fitted to Thorlabs FB450/550/650-10 hard-coated filter
scans (rms residual < 0.3 % of full transmission; see tests/spectral/test_bands.py).
"""

from __future__ import annotations

import dataclasses
import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from spectral.core.errors import SpectralError
from spectral.core.wavelengths import WAVELENGTHS, validate_spectrum
from spectral.estimation.bands_io import (
    DATA_DIR,
    JSON_FORMAT,
    JSON_VERSION,
    QE_FILE,
    parse_band_json,
    rgb_camera_sensitivities,
)
from spectral.estimation.noise import CameraNoise

WHITE_SIGNAL = 0.5
FILTER_PEAK = 0.55
FILTER_ORDER = 2.8
FILTER_BLOCKING = 1e-6  # ~OD 6, the far out-of-band level of the scans
DEFAULT_CENTERS_NM = tuple(np.arange(400.0, 701.0, 20.0))
DEFAULT_FWHM_NM = 20.0
DEFAULT_LAMP = "Kinoton 75P"


@dataclasses.dataclass(frozen=True, eq=False)
class BandModel:
    """Sensitivities of an N-band camera on an M-sample grid.

    Attributes
    ----------
    H : (N, M) float64, c = H @ f for reflectance f (M,).
    wavelengths : (M,) nm.
    centers_nm, fwhm_nm : (N,) nominal band centres and widths (nm).
    names : N band names.
    noise : camera noise model, or None.
    description : free text (provenance).
    """

    H: np.ndarray
    wavelengths: np.ndarray
    centers_nm: np.ndarray
    fwhm_nm: np.ndarray
    names: tuple[str, ...]
    noise: CameraNoise | None = None
    description: str = ""

    def __post_init__(self):
        H = _frozen(np.atleast_2d(np.asarray(self.H, dtype=float)))
        wl = _frozen(np.asarray(self.wavelengths, dtype=float))
        n, m = H.shape
        if wl.shape != (m,):
            raise SpectralError(f"band model: H has {m} wavelength samples, grid has {wl.shape}")
        if not np.all(np.isfinite(H)):
            raise SpectralError("band model: H contains NaN or inf")
        for field, value in (("H", H), ("wavelengths", wl)):
            object.__setattr__(self, field, value)
        for field in ("centers_nm", "fwhm_nm"):
            arr = _frozen(np.asarray(getattr(self, field), dtype=float).reshape(-1))
            if arr.shape != (n,):
                raise SpectralError(f"band model: {field} has {arr.size} entries, expected {n}")
            object.__setattr__(self, field, arr)
        names = tuple(str(x) for x in self.names)
        if len(names) != n:
            raise SpectralError(f"band model: {len(names)} names for {n} bands")
        object.__setattr__(self, "names", names)

    def __eq__(self, other) -> bool:
        if not isinstance(other, BandModel):
            return NotImplemented
        return (
            self.H.shape == other.H.shape
            and np.array_equal(self.H, other.H)
            and np.array_equal(self.wavelengths, other.wavelengths)
            and np.array_equal(self.centers_nm, other.centers_nm, equal_nan=True)
            and np.array_equal(self.fwhm_nm, other.fwhm_nm, equal_nan=True)
            and (self.names, self.noise, self.description)
            == (other.names, other.noise, other.description)
        )

    def __hash__(self) -> int:
        # arrays are read-only, so the model can key caches (e.g. of G per band model)
        return hash((self.H.tobytes(), self.wavelengths.tobytes(), self.names, self.noise))

    @property
    def n_bands(self) -> int:
        return int(self.H.shape[0])

    def white_signal(self) -> np.ndarray:
        """(N,) signal of a perfect white diffuser (reflectance 1)."""
        return self.H.sum(axis=1)

    # --- constructors ---------------------------------------------------------

    @classmethod
    def default(cls, wavelengths: np.ndarray = WAVELENGTHS) -> BandModel:
        """The seed rig: xenon lamp × 16 band-pass filters 400–700 nm / 20 nm FWHM × KAF-8300.

        Cached per grid (the model is immutable), so calling it often is cheap.
        """
        return _default_model(tuple(np.asarray(wavelengths, dtype=float).tolist()))

    @classmethod
    def _build_default(cls, wl: np.ndarray) -> BandModel:
        from spectral.core.illuminants import illuminant

        filters = bandpass_transmittance(wl, np.asarray(DEFAULT_CENTERS_NM), DEFAULT_FWHM_NM)
        H = _scale_to_white(illuminant(DEFAULT_LAMP, wl) * kaf8300_qe(wl) * filters)
        return cls(
            H,
            wl,
            np.asarray(DEFAULT_CENTERS_NM),
            np.full(len(DEFAULT_CENTERS_NM), DEFAULT_FWHM_NM),
            tuple(f"F{c:.0f}" for c in DEFAULT_CENTERS_NM),
            CameraNoise(),
            "xenon (Kinoton 75P) x 16 band-pass 400-700/20 nm FWHM 20 nm (Butterworth n=2.8, "
            "T=0.55) x KAF-8300 QE; per-band exposure: white = 0.5 full scale",
        )

    @classmethod
    def gaussian(
        cls,
        centers_nm,
        fwhm_nm,
        wavelengths: np.ndarray = WAVELENGTHS,
        lamp=None,
        qe=None,
        noise: CameraNoise | None = None,
    ) -> BandModel:
        """Gaussian bands (× optional lamp and QE arrays (M,), or lamp an illuminant spec)."""
        wl = np.asarray(wavelengths, dtype=float)
        c = np.atleast_1d(np.asarray(centers_nm, dtype=float))
        w = np.broadcast_to(np.asarray(fwhm_nm, dtype=float), c.shape)
        if np.any(w <= 0):
            raise SpectralError(f"band FWHM must be > 0 nm, got {w.min():g}")
        sigma = w[:, None] / (2.0 * np.sqrt(2.0 * np.log(2.0)))
        rows = np.exp(-0.5 * ((wl[None, :] - c[:, None]) / sigma) ** 2)
        rows = rows * _spectral_factor(lamp, wl, "lamp") * _spectral_factor(qe, wl, "qe")
        return cls(
            _scale_to_white(rows),
            wl,
            c,
            w,
            tuple(f"G{x:.0f}" for x in c),
            noise,
            f"{c.size} Gaussian bands",
        )

    @classmethod
    def gaussian_set(
        cls,
        n: int,
        lo: float = 400.0,
        hi: float = 700.0,
        fwhm_nm: float | None = None,
        wavelengths: np.ndarray = WAVELENGTHS,
        **kwargs,
    ) -> BandModel:
        """n Gaussian bands evenly spread over [lo, hi]; FWHM defaults to the spacing."""
        if int(n) < 1:
            raise SpectralError(f"need at least one band, got n={n}")
        centers = np.linspace(lo, hi, int(n)) if n > 1 else np.array([(lo + hi) / 2.0])
        width = fwhm_nm if fwhm_nm is not None else (hi - lo) / max(int(n) - 1, 1)
        return cls.gaussian(centers, width, wavelengths, **kwargs)

    @classmethod
    def identity(cls, wavelengths: np.ndarray = WAVELENGTHS) -> BandModel:
        """A spectroradiometer: one band per grid sample, c = f (not scaled)."""
        wl = np.asarray(wavelengths, dtype=float)
        step = np.gradient(wl) if wl.size > 1 else np.ones(1)
        return cls(
            np.eye(wl.size),
            wl,
            wl,
            step,
            tuple(f"{x:g} nm" for x in wl),
            None,
            "identity (spectroradiometer)",
        )

    @classmethod
    def from_rgb_camera(
        cls, name_or_csv: str | Path, wavelengths: np.ndarray = WAVELENGTHS
    ) -> BandModel:
        """An RGB camera: colour's MSDS_CAMERA_SENSITIVITIES, a bundled camera
        (:data:`spectral.estimation.bands_io.RGB_CAMERA_FILES`) or a CSV (wavelength, r, g, b[, ...];
        header optional).

        Sensitivities are zero outside their tabulated range (cameras have UV/IR cut
        filters); each channel is scaled so that white gives ``WHITE_SIGNAL``.
        """
        wl = np.asarray(wavelengths, dtype=float)
        names, src_wl, values = rgb_camera_sensitivities(name_or_csv)
        rows = np.stack([resample_zero(src_wl, v, wl) for v in values])
        if np.any(rows.sum(axis=1) <= 0):
            raise SpectralError(f"camera {name_or_csv}: a channel has no sensitivity on the grid")
        centers = (rows * wl).sum(axis=1) / rows.sum(axis=1)
        return cls(
            _scale_to_white(rows),
            wl,
            centers,
            _fwhm_of(rows, wl),
            tuple(names),
            None,
            f"RGB camera {name_or_csv}",
        )

    # --- JSON ---------------------------------------------------------------

    def to_json(self, path: str | Path) -> None:
        """Write the model as JSON (format in docs/formats.md, "Band model (JSON)")."""
        doc = {
            "format": JSON_FORMAT,
            "version": JSON_VERSION,
            "description": self.description,
            "noise": None if self.noise is None else self.noise.to_dict(),
            "bands": [
                {
                    "name": n,
                    "center_nm": float(c),
                    "fwhm_nm": float(w),
                    "sensitivity": np.column_stack([self.wavelengths, row]).tolist(),
                }
                for n, c, w, row in zip(
                    self.names, self.centers_nm, self.fwhm_nm, self.H, strict=True
                )
            ],
        }
        Path(path).write_text(json.dumps(doc, indent=1))

    @classmethod
    def from_json(cls, path: str | Path) -> BandModel:
        """Read a model written by :meth:`to_json`; all bands must share one grid."""
        return cls(**parse_band_json(path))


def bandpass_transmittance(
    wavelengths,
    centers_nm,
    fwhm_nm,
    peak: float = FILTER_PEAK,
    order: float = FILTER_ORDER,
    blocking: float = FILTER_BLOCKING,
) -> np.ndarray:
    """Butterworth-like interference filter transmittance (0–1).

    Parameters
    ----------
    wavelengths : (M,) nm.
    centers_nm, fwhm_nm : (...) broadcastable centre and FWHM (nm).

    Returns
    -------
    (..., M) T = peak / (1 + |2 (λ − c) / FWHM|^(2 order)) + blocking.
    """
    wl = np.asarray(wavelengths, dtype=float)
    c = np.asarray(centers_nm, dtype=float)[..., None]
    w = np.asarray(fwhm_nm, dtype=float)[..., None]
    x = np.abs(2.0 * (wl - c) / w)
    return peak / (1.0 + x ** (2.0 * order)) + blocking


@lru_cache(maxsize=16)
def _default_model(grid: tuple[float, ...]) -> BandModel:
    return BandModel._build_default(np.asarray(grid))


@lru_cache(maxsize=1)
def _qe_table() -> np.ndarray:
    return np.genfromtxt(DATA_DIR / QE_FILE, delimiter=",", skip_header=1)


def kaf8300_qe(wavelengths: np.ndarray = WAVELENGTHS) -> np.ndarray:
    """Quantum efficiency (0–1) of the KAF-8300 CCD (bundled gunagala curve), (M,)."""
    data = _qe_table()
    return resample_zero(data[:, 0], data[:, 1], np.asarray(wavelengths, dtype=float))


def resample_zero(src_wl, values, wavelengths) -> np.ndarray:
    """Validate and linearly resample a sensitivity curve; zero outside its range."""
    wl, v = validate_spectrum(src_wl, values, what="sensitivity")
    return np.interp(np.asarray(wavelengths, dtype=float), wl, v, left=0.0, right=0.0)


def _spectral_factor(value, wl: np.ndarray, what: str) -> np.ndarray:
    if value is None:
        return np.ones_like(wl)
    if isinstance(value, (str, Path)):
        from spectral.core.illuminants import illuminant

        return illuminant(value, wl)
    arr = np.asarray(value, dtype=float)
    if arr.shape != wl.shape:
        raise SpectralError(f"{what}: expected shape {wl.shape} (the grid), got {arr.shape}")
    return arr


def _scale_to_white(rows: np.ndarray, white: float = WHITE_SIGNAL) -> np.ndarray:
    total = rows.sum(axis=1, keepdims=True)
    if np.any(total <= 0):
        raise SpectralError("a band has zero sensitivity on the wavelength grid")
    return rows * (white / total)


def _fwhm_of(rows: np.ndarray, wl: np.ndarray) -> np.ndarray:
    """Width (nm) of the region where each row is above half its maximum."""
    above = rows >= 0.5 * rows.max(axis=1, keepdims=True)
    first = np.argmax(above, axis=1)
    last = wl.size - 1 - np.argmax(above[:, ::-1], axis=1)
    return wl[last] - wl[first]


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr
