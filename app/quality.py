"""Automatic "just enough" settings: ``spectracad render --quality auto --target-de 1.0``.

For the view at hand (its scene, materials, lights and illuminants) :func:`choose` renders a
small probe of the same view with each candidate setting of each knob, cheapest first, and
keeps the cheapest one whose ΔE00 against the probe's *converged* render (every knob at its
finest setting) stays within that knob's share of the target. Knobs and candidates are the
registry :data:`KNOBS`. The knobs in :data:`RELIGHT_KNOBS` (the wavelength step) change only G
and the relight matrices, so they are judged by relighting the converged probe's band images
(20/10/5 nm against 1 nm), with no ray cast. The result says what it chose and why, e.g.
"10 nm is enough for D65" or "FL11 needs 5 nm", with the figures measured.

What the target bounds: the error the chosen settings add over the converged product. The
product's own floor (band model, estimation, 1 sample per pixel) is not seen here; the bench
(``spectracad bench``) measures the total against an independent ground truth, and verifies
these choices on scenes that were not used to set :data:`SHARE` or the candidates.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import spectral
from app.settings import DEFAULT_WAVELENGTH_STEP
from spectral import colorimetry

#: knob (RenderSettings field) -> candidates, cheapest first; the last one is the converged one.
KNOBS = {
    "pixel_fraction": (8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1),
    "interpolation": ("nearest", "multilinear"),
    "wavelength_step": (20.0, 10.0, 5.0, 1.0),
}
#: knobs judged by relighting the converged probe (no ray cast, no shading)
RELIGHT_KNOBS = ("wavelength_step",)
#: the render grid step without --quality auto (nm)
DEFAULT_STEP_NM = DEFAULT_WAVELENGTH_STEP
#: fraction of the target each knob may use (the knobs' errors add up: 3 knobs, some margin)
SHARE = 0.3
PROBE_WIDTH = 160


@dataclass
class QualityChoice:
    """What :func:`choose` picked: settings changes, the reasons, and every figure it measured."""

    changes: dict
    reasons: list[str]
    figures: dict = field(default_factory=dict)
    step_nm: float = DEFAULT_STEP_NM
    combined_de: float = float("nan")
    seconds: float = 0.0

    def apply(self, settings):
        return settings.with_(**self.changes)

    def report(self) -> str:
        return "\n".join(self.reasons)

    def to_dict(self) -> dict:
        """Plain JSON data (``render --json``): the same changes and reasons the CLI prints."""
        figures = {k: {f"{c:g}" if isinstance(c, float) else str(c): {"dE": de, "ms": ms}
                       for c, (de, ms) in v.items()} for k, v in self.figures.items()}
        return {"changes": dict(self.changes), "reasons": list(self.reasons), "figures": figures,
                "combined_de": self.combined_de, "seconds": self.seconds}


def _probe(pipe, width: int, **changes):
    from app.pipeline import Pipeline

    s = pipe.settings
    height = max(2, round(width * s.height / s.width))
    probe = Pipeline(pipe.scene, s.with_(width=width, height=height, **changes))
    probe.set_camera(pipe.camera())
    return probe


def _white(pipe) -> np.ndarray:
    wl = spectral.WAVELENGTHS
    S = spectral.illuminant(pipe.settings.illuminant, wl)
    return np.asarray(colorimetry.illuminant_white_XYZ(S, wl), float) * pipe.settings.exposure


def mean_de(XYZ, hit, ref_XYZ, ref_hit, white) -> float:
    """Mean ΔE00 over the pixels both images hit (0 when they share none)."""
    mask = hit & ref_hit
    if not mask.any():
        return 0.0
    return float(np.mean(colorimetry.delta_E00_XYZ(XYZ[mask], ref_XYZ[mask], white)))


def _knob_errors(pipe, width: int, ref_probe, ref, white, scale: float,
                 budget: float) -> tuple[dict, dict]:
    """Per knob: {candidate: (ΔE, ms)} until the first one within budget; and the pick."""
    figures, picks = {}, {}
    fixed = {k: KNOBS[k][-1] for k in RELIGHT_KNOBS}  # so geometry errors do not include them
    for name, candidates in KNOBS.items():
        figures[name] = {}
        picks[name] = candidates[-1]
        for value in candidates[:-1]:
            t0 = time.perf_counter()
            if name in RELIGHT_KNOBS:
                XYZ, hit = _relit(ref_probe, name, value)
            else:
                v = value * scale if name == "pixel_fraction" else value
                frame = _probe(pipe, width, **{**fixed, name: v}).render()
                XYZ, hit = frame.XYZ, frame.hit
            de = mean_de(XYZ, hit, ref.XYZ, ref.hit, white)
            figures[name][value] = (de, (time.perf_counter() - t0) * 1e3)
            if de <= budget:
                picks[name] = value
                break
    return figures, picks


def _relit(probe, name: str, value) -> tuple[np.ndarray, np.ndarray]:
    """XYZ and hit of ``probe`` with one relight knob changed, then the knob set back."""
    before = probe.settings
    probe.settings = before.with_(**{name: value})
    try:
        frame = probe.render()
        return frame.XYZ.copy(), frame.hit
    finally:
        probe.settings = before


def step_errors(probe, white) -> dict:
    """ΔE00 (mean over hit pixels) of the probe relit at each candidate step against 1 nm.

    Relight only: ``probe`` keeps its G-buffer and band images (see ``probe.counters``).
    """
    steps = KNOBS["wavelength_step"]
    ref, hit = _relit(probe, "wavelength_step", steps[-1])
    return {step: mean_de(_relit(probe, "wavelength_step", step)[0], hit, ref, hit, white)
            for step in steps[:-1]}


def _illuminant_label(pipe) -> str:
    s = pipe.settings
    names = dict.fromkeys(pipe.illuminant_of(spec.group) for spec in s.lights)
    return " + ".join(names) or s.illuminant


def _step_reason(errors: dict, budget: float, illuminant: str) -> tuple[float, str]:
    """The coarsest step within ``budget`` (1 nm if none) and a sentence with the figures."""
    steps = KNOBS["wavelength_step"]
    enough = [s for s in steps[:-1] if s in errors and errors[s] <= budget]
    step = max(enough) if enough else steps[-1]
    figs = ", ".join(f"{s:g} nm ΔE {de:.2f}" for s, de in errors.items())
    coarser_failed = any(s > step for s in errors)
    if step > DEFAULT_STEP_NM or not coarser_failed:
        why = f"{step:g} nm is enough for {illuminant}"
    else:
        why = f"{illuminant} needs {step:g} nm"
    return step, (f"wavelength_step = {step:g} nm: {why} (wavelength step against 1 nm: {figs}; "
                  f"budget ΔE {budget:.2f})")


def choose(pipe, target_de: float = 1.0, probe_width: int | None = None) -> QualityChoice:
    """Cheapest settings whose added error stays within ``target_de`` (ΔE00, mean) for ``pipe``.

    Parameters
    ----------
    pipe : app.pipeline.Pipeline, the view to render (not modified).
    target_de : mean ΔE00 budget over the converged render of the same view.
    probe_width : width of the probe renders, pixels (default :data:`PROBE_WIDTH`); the chord
        error is scaled so that the probe's mesh is the one the full view would get.
    """
    if not np.isfinite(target_de) or target_de <= 0:
        raise ValueError(f"--target-de must be a positive number, got {target_de}")
    t0 = time.perf_counter()
    width = min(int(probe_width or PROBE_WIDTH), pipe.settings.width)
    scale = width / pipe.settings.width  # chord error in probe pixels = final pixels × scale
    white, budget = _white(pipe), SHARE * target_de
    converged = {k: (v[-1] * scale if k == "pixel_fraction" else v[-1]) for k, v in KNOBS.items()}
    ref_probe = _probe(pipe, width, **converged)
    ref = ref_probe.render()
    figures, picks = _knob_errors(pipe, width, ref_probe, ref, white, scale, budget)
    chosen = _probe(pipe, width, **{k: (v * scale if k == "pixel_fraction" else v)
                                     for k, v in picks.items()}).render()
    combined = mean_de(chosen.XYZ, chosen.hit, ref.XYZ, ref.hit, white)
    reasons = [_knob_reason(k, picks[k], figures[k], budget, pipe) for k in KNOBS]
    reasons.append(f"combined: ΔE {combined:.2f} over the converged probe render "
                   f"(target {target_de:g}, {width}×{ref.hit.shape[0]} probe)")
    return QualityChoice(dict(picks), reasons, figures, picks["wavelength_step"], combined,
                         time.perf_counter() - t0)


def _knob_reason(name: str, pick, figures: dict, budget: float, pipe=None) -> str:
    if name == "wavelength_step":
        errors = {s: de for s, (de, _) in figures.items()}
        return _step_reason(errors, budget, _illuminant_label(pipe))[1]
    tried = ", ".join(f"{v:g}: ΔE {de:.2f}" if isinstance(v, float) else f"{v}: ΔE {de:.2f}"
                      for v, (de, _) in figures.items())
    last = KNOBS[name][-1]
    if pick == last:
        return f"{name} = {pick}: every cheaper setting exceeds ΔE {budget:.2f} ({tried})"
    return f"{name} = {pick}: the cheapest within ΔE {budget:.2f} ({tried})"
