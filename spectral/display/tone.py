"""Per-channel tone responses: drive signal in [0, 1] <-> linear light in [0, 1].

Linear light is the channel's output above black relative to full drive, so every
response maps 0 -> 0 and 1 -> 1. Three kinds (registry :data:`TONE_KINDS`):

* ``"gamma"``: linear = drive ** gamma, one exponent per channel;
* ``"sRGB"``: the IEC 61966-2-1 curve on every channel;
* ``"lut"``: a measured 1D table per channel, ``drive`` (K,) strictly increasing from
  0 to 1 and ``linear`` (P, K) non-decreasing from 0 to 1, interpolated linearly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spectral.core.colorimetry import decode_sRGB, encode_sRGB
from spectral.core.errors import SpectralError

TONE_KINDS = ("gamma", "sRGB", "lut")
_LUT_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class ToneResponse:
    """Tone response of P channels (see module docstring for the kinds)."""

    kind: str
    gamma: tuple[float, ...] = ()
    drive: np.ndarray | None = None
    linear: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in TONE_KINDS:
            raise SpectralError(f"tone kind {self.kind!r} unknown; known: {', '.join(TONE_KINDS)}")
        if self.kind == "gamma":
            g = np.asarray(self.gamma, float)
            if g.ndim != 1 or g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
                raise SpectralError(f"tone gamma must be positive finite numbers, got {self.gamma}")
            object.__setattr__(self, "gamma", tuple(float(x) for x in g))
        if self.kind == "lut":
            object.__setattr__(self, "drive", np.asarray(self.drive, float))
            object.__setattr__(self, "linear", np.atleast_2d(np.asarray(self.linear, float)))
            _validate_lut(self.drive, self.linear)

    @classmethod
    def gamma_all(cls, gamma: float, n: int) -> ToneResponse:
        """The same exponent on ``n`` channels."""
        return cls("gamma", gamma=(float(gamma),) * n)

    def n_channels(self) -> int | None:
        """Channels described, or None for a kind that fits any count (sRGB)."""
        if self.kind == "gamma":
            return len(self.gamma)
        if self.kind == "lut":
            return self.linear.shape[0]
        return None

    def to_linear(self, signals: np.ndarray) -> np.ndarray:
        """Drive signals (..., P) in [0, 1] -> linear light (..., P) in [0, 1]."""
        s = np.clip(np.asarray(signals, float), 0.0, 1.0)
        if self.kind == "gamma":
            return s ** np.asarray(self.gamma)
        if self.kind == "sRGB":
            return decode_sRGB(s)
        return _interp_channels(s, self.drive[None, :].repeat(len(self.linear), 0), self.linear)

    def to_signals(self, linear: np.ndarray) -> np.ndarray:
        """Linear light (..., P) -> drive signals (..., P) in [0, 1] (the inverse response)."""
        a = np.clip(np.asarray(linear), 0.0, 1.0)
        if self.kind == "gamma":
            return a ** (1.0 / np.asarray(self.gamma, dtype=a.dtype))
        if self.kind == "sRGB":
            return encode_sRGB(a)
        return _interp_channels(a, self.linear, self.drive[None, :].repeat(len(self.linear), 0))

    def to_json(self) -> dict:
        if self.kind == "gamma":
            return {"kind": "gamma", "gamma": list(self.gamma)}
        if self.kind == "sRGB":
            return {"kind": "sRGB"}
        return {"kind": "lut", "drive": self.drive.tolist(), "linear": self.linear.tolist()}

    @classmethod
    def from_json(cls, d: dict) -> ToneResponse:
        try:
            kind = d["kind"]
            if kind == "gamma":
                g = d["gamma"]
                return cls("gamma", gamma=tuple(g) if np.ndim(g) else (float(g),))
            if kind == "lut":
                return cls("lut", drive=d["drive"], linear=d["linear"])
            return cls(kind)
        except (KeyError, TypeError) as exc:
            raise SpectralError(f"tone response: bad entry {d!r} ({exc})") from exc


def _validate_lut(drive: np.ndarray, linear: np.ndarray) -> None:
    if drive.ndim != 1 or drive.size < 2 or linear.ndim != 2 or linear.shape[1] != drive.size:
        raise SpectralError(
            f"tone LUT: drive must be (K,) and linear (P, K); got {drive.shape} and {linear.shape}"
        )
    if not (np.all(np.isfinite(drive)) and np.all(np.isfinite(linear))):
        raise SpectralError("tone LUT: values must be finite")
    if np.any(np.diff(drive) <= 0) or abs(drive[0]) > _LUT_TOL or abs(drive[-1] - 1) > _LUT_TOL:
        raise SpectralError("tone LUT: drive must increase strictly from 0 to 1")
    steps = np.diff(linear, axis=1)
    if np.any(steps < -_LUT_TOL):
        ch, k = np.argwhere(steps < -_LUT_TOL)[0]
        raise SpectralError(
            f"tone LUT: channel {ch} is not monotonic (linear falls from {linear[ch, k]:g} "
            f"to {linear[ch, k + 1]:g} at drive {drive[k + 1]:g})"
        )
    if np.any(np.abs(linear[:, 0]) > _LUT_TOL) or np.any(np.abs(linear[:, -1] - 1) > _LUT_TOL):
        raise SpectralError("tone LUT: linear light must go from 0 at drive 0 to 1 at drive 1")


def _interp_channels(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Per-channel np.interp: x (..., P), tables xp, fp (P, K)."""
    out = np.empty_like(x)
    for ch in range(x.shape[-1]):
        out[..., ch] = np.interp(x[..., ch], xp[ch], fp[ch])
    return out
