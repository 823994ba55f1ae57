"""High dynamic range: exposure bracketing and the merge of a bracket to a linear signal rate.

Exposures live on a ladder ``t_k = base_s * factor**k`` (integer k) so that dark frames
can be cached per exposure and reused by every pose until the next white-reference step.

The merge is the inverse-variance weighted mean of the dark-subtracted rates
``(I_k - D_k) / t_k``: with shot noise (``gain`` electrons per DN) and read noise
(``read_noise_dn``), ``var_k ≈ (read² + max(I_k - D_k, 0) / gain) / t_k²``, so long
exposures dominate where they are valid. A pixel at or above ``saturation`` (or within
``margin`` DN of it) has weight zero in that frame; a pixel saturated in every frame has
no estimate (NaN) and is flagged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.errors import RigError

#: default 12-bit full scale of the seed camera (ORCA-ER class)
FULL_SCALE_12BIT = 4095


class SaturatedError(RigError):
    """The shortest allowed exposure still saturates the region of interest."""


@dataclass(frozen=True)
class HDRResult:
    """A merged bracket.

    Attributes
    ----------
    rate : float array (...), dark-subtracted signal rate, DN per second (NaN: no valid frame)
    saturated : bool array (...), pixels saturated in every frame
    n_valid : int array (...), frames that contributed to each pixel
    """

    rate: np.ndarray
    saturated: np.ndarray
    n_valid: np.ndarray


def ladder(k, base_s: float, factor: float):
    """Exposure (s) of ladder index ``k``: ``base_s * factor**k``."""
    return base_s * np.power(float(factor), np.asarray(k, float))


def merge_hdr(frames, exposures_s, darks=None, *, saturation: float = FULL_SCALE_12BIT,
              margin: float = 0.0, read_noise_dn: float = 2.0, gain: float = 1.0) -> HDRResult:
    """Merge a bracket of raw frames into one linear rate image.

    Parameters
    ----------
    frames : array (K, ...) of raw counts (DN), any integer or float dtype
    exposures_s : array (K,), exposure of each frame (s), > 0
    darks : array (K, ...) or (K,) or None; dark frame (or level) for each exposure, DN
    saturation : raw level at and above which a pixel is saturated (DN)
    margin : DN below ``saturation`` also treated as saturated (non-linear knee)
    read_noise_dn, gain : noise model of the weights (DN rms; electrons per DN)

    Returns
    -------
    HDRResult
    """
    raw = np.asarray(frames, dtype=float)
    t = np.asarray(exposures_s, dtype=float)
    if raw.ndim < 1 or t.shape != raw.shape[:1]:
        raise RigError(f"need one exposure per frame: frames {raw.shape}, exposures {t.shape}")
    if np.any(t <= 0):
        raise RigError(f"exposures must be > 0 s, got {t}")
    dark = np.zeros_like(raw) if darks is None else np.asarray(darks, float)
    dark = dark.reshape(dark.shape + (1,) * (raw.ndim - dark.ndim))
    signal = raw - dark
    tb = t.reshape((-1,) + (1,) * (raw.ndim - 1))
    valid = raw < saturation - margin
    var = (read_noise_dn ** 2 + np.maximum(signal, 0.0) / gain) / tb ** 2
    w = np.where(valid, 1.0 / var, 0.0)
    wsum = w.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(wsum > 0, (w * signal / tb).sum(axis=0) / wsum, np.nan)
    return HDRResult(rate=rate, saturated=~valid.any(axis=0), n_valid=valid.sum(axis=0))


@dataclass(frozen=True)
class Bracket:
    """Frames of one band at one pose, in acquisition order, with their ladder indices."""

    indices: tuple[int, ...]
    frames: tuple[np.ndarray, ...]


def auto_bracket(acquire: Callable[[int], np.ndarray], start_k: int, *, k_min: int, k_max: int,
                 saturation: float = FULL_SCALE_12BIT, low_fraction: float = 0.25,
                 max_frames: int = 8, roi=None,
                 enough: Callable[[int, np.ndarray], bool] | None = None) -> Bracket:
    """Take frames until the shortest has no saturated ROI pixel and the longest reaches
    ``low_fraction`` of full scale, or satisfies ``enough`` (or the ladder ends).

    Parameters
    ----------
    acquire : callable(k) -> raw frame; takes one frame at ladder index ``k``
    start_k : first ladder index (e.g. the previous pose's choice for this band)
    k_min, k_max : shortest and longest allowed ladder indices
    roi : index expression selecting the region of interest of a frame (None: whole frame)
    enough : callable(k, roi frame) -> bool, optional; a dim frame that satisfies it ends
        the lengthening (e.g. :func:`roi_snr` above a target: the ROI mean is what is kept)

    Raises
    ------
    SaturatedError
        The shortest exposure (``k_min``) saturates, or ``max_frames`` was not enough.
    """
    roi = slice(None) if roi is None else roi
    taken: dict[int, np.ndarray] = {}

    def take(k: int) -> np.ndarray:
        if len(taken) >= max_frames:
            raise SaturatedError(f"bracket not settled after {max_frames} frames "
                                 f"(ladder indices {sorted(taken)})")
        taken[k] = np.asarray(acquire(k))
        return taken[k][roi]

    k = int(np.clip(start_k, k_min, k_max))
    peak = take(k).max()
    lo = hi = k
    while peak >= saturation and lo > k_min:     # shorten until nothing saturates
        lo -= 1
        peak = take(lo).max()
    if peak >= saturation:
        raise SaturatedError(f"ROI saturated ({peak:.0f} DN >= {saturation}) at the shortest "
                             f"exposure (ladder index {k_min})")
    def dim(k: int, roi_frame: np.ndarray) -> bool:
        if roi_frame.max() >= low_fraction * saturation:
            return False
        return enough is None or not enough(k, roi_frame)

    top = taken[hi][roi]
    while dim(hi, top) and hi < k_max:               # lengthen while too dim
        hi += 1
        top = take(hi)
    order = sorted(taken)
    return Bracket(indices=tuple(order), frames=tuple(taken[i] for i in order))


def roi_snr(frame, dark, *, gain: float = 4.5, read_noise_dn: float = 2.0) -> float:
    """Signal-to-noise ratio of the ROI mean of one dark-subtracted frame.

    frame, dark : ROI arrays (DN); gain : electrons per DN; read_noise_dn : DN rms.
    The dark frame's own read noise is counted (variance 2 read²).
    """
    signal = np.asarray(frame, float) - np.asarray(dark, float)
    mean = float(signal.mean())
    if mean <= 0:
        return 0.0
    var_pixel = mean / gain + 2.0 * read_noise_dn ** 2
    return mean * np.sqrt(signal.size / var_pixel)


def roi_mean(image: np.ndarray, roi=None) -> float:
    """Mean of the region of interest of a merged image (the BTF -> BRDF step); NaN if any
    pixel of the ROI has no estimate (a saturated ROI is never averaged silently)."""
    values = np.asarray(image, float)[slice(None) if roi is None else roi]
    return float(np.mean(values))
