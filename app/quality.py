"""Automatic "just enough" settings: ``spectracad render --quality auto --target-de 1.0``.

For the view at hand (its scene, materials, lights and illuminants) :func:`choose` renders a
small probe of the same view with each candidate setting of each knob, cheapest first, and
keeps the cheapest one whose ΔE00 against the probe's *converged* render (every knob at its
finest setting) stays within that knob's share of the target. Knobs and candidates are the
registry :data:`KNOBS`; the wavelength step is judged the same way on the probe's band images
(relight at 20/10/5 nm against 1 nm). The result says what it chose and why.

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
from spectral import colorimetry

#: knob (RenderSettings field) -> candidates, cheapest first; the last one is the converged one.
KNOBS = {
    "pixel_fraction": (8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1),
    "interpolation": ("nearest", "multilinear"),
}
#: wavelength steps (nm), coarsest first, judged against 1 nm
STEPS_NM = (20.0, 10.0, 5.0)
#: the pipeline's grid step (nm): what the render uses whatever step would suffice
PIPELINE_STEP_NM = float(spectral.wavelengths.grid_step(spectral.WAVELENGTHS))
#: fraction of the target each knob may use (the knobs' errors add up: 3 knobs, some margin)
SHARE = 0.3
PROBE_WIDTH = 160


@dataclass
class QualityChoice:
    """What :func:`choose` picked: settings changes, the reasons, and every figure it measured."""

    changes: dict
    reasons: list[str]
    figures: dict = field(default_factory=dict)
    step_nm: float = PIPELINE_STEP_NM
    combined_de: float = float("nan")
    seconds: float = 0.0

    def apply(self, settings):
        return settings.with_(**self.changes)

    def report(self) -> str:
        return "\n".join(self.reasons)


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


def _knob_errors(pipe, width: int, ref, white, scale: float, budget: float) -> tuple[dict, dict]:
    """Per knob: {candidate: (ΔE, ms)} until the first one within budget; and the pick."""
    figures, picks = {}, {}
    for name, candidates in KNOBS.items():
        figures[name] = {}
        picks[name] = candidates[-1]
        for value in candidates[:-1]:
            v = value * scale if name == "pixel_fraction" else value
            t0 = time.perf_counter()
            frame = _probe(pipe, width, **{name: v}).render()
            de = mean_de(frame.XYZ, frame.hit, ref.XYZ, ref.hit, white)
            figures[name][value] = (de, (time.perf_counter() - t0) * 1e3)
            if de <= budget:
                picks[name] = value
                break
    return figures, picks


def _resampled_H(H: np.ndarray, wl_from: np.ndarray, wl: np.ndarray) -> np.ndarray:
    """H on another grid; c = H f is a sum over samples, so rows scale with the step."""
    from spectral.wavelengths import grid_step

    rows = np.stack([np.interp(wl, wl_from, row, left=0.0, right=0.0) for row in H])
    return rows * (grid_step(wl) / grid_step(wl_from))


def step_errors(probe, white) -> dict:
    """ΔE00 (mean over hit pixels) of relighting the probe's bands at each step vs 1 nm."""
    s, bands = probe.settings, probe.band_images()
    H5, wl5 = probe.band_model().H, probe.wavelengths
    hit = probe.gbuffer().hit

    def relit(step):
        wl = spectral.make_grid(380.0, 780.0, step)
        from app import stages

        G = spectral.estimation_matrix(s.estimator, _resampled_H(H5, wl5, wl), prior=s.prior,
                                       noise=stages._noise_value(s.noise), wavelengths=wl)
        mats = {g: spectral.relight_matrix(G, spectral.illuminant(probe.illuminant_of(g), wl), wl,
                                           exposure=s.exposure) for g in bands}
        return spectral.relight(bands, mats)

    ref = relit(1.0)
    return {step: mean_de(relit(step), hit, ref, hit, white) for step in STEPS_NM}


def _step_reason(errors: dict, budget: float, illuminant: str) -> tuple[float, str]:
    enough = [s for s in STEPS_NM if errors[s] <= budget]
    step = max(enough) if enough else 1.0
    figs = ", ".join(f"{s:g} nm ΔE {errors[s]:.2f}" for s in STEPS_NM)
    if step >= PIPELINE_STEP_NM:
        why = (f"wavelength step: {step:g} nm is enough for {illuminant} ({figs}); "
               f"the pipeline renders at {PIPELINE_STEP_NM:g} nm")
    else:
        why = (f"wavelength step: {illuminant} needs {step:g} nm ({figs}); the pipeline renders at "
               f"{PIPELINE_STEP_NM:g} nm, so its colours may miss the target by "
               f"ΔE {errors.get(PIPELINE_STEP_NM, float('nan')):.2f}")
    return step, why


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
    figures, picks = _knob_errors(pipe, width, ref, white, scale, budget)
    steps = step_errors(ref_probe, white)
    step, step_why = _step_reason(steps, budget, pipe.settings.illuminant)
    chosen = _probe(pipe, width, **{k: (v * scale if k == "pixel_fraction" else v)
                                     for k, v in picks.items()}).render()
    combined = mean_de(chosen.XYZ, chosen.hit, ref.XYZ, ref.hit, white)
    reasons = [_knob_reason(k, picks[k], figures[k], budget) for k in KNOBS] + [step_why]
    reasons.append(f"combined: ΔE {combined:.2f} over the converged probe render "
                   f"(target {target_de:g}, {width}×{ref.hit.shape[0]} probe)")
    return QualityChoice(dict(picks), reasons, {**figures, "step_nm": steps}, step, combined,
                         time.perf_counter() - t0)


def _knob_reason(name: str, pick, figures: dict, budget: float) -> str:
    tried = ", ".join(f"{v:g}: ΔE {de:.2f}" if isinstance(v, float) else f"{v}: ΔE {de:.2f}"
                      for v, (de, _) in figures.items())
    last = KNOBS[name][-1]
    if pick == last:
        return f"{name} = {pick}: every cheaper setting exceeds ΔE {budget:.2f} ({tried})"
    return f"{name} = {pick}: the cheapest within ΔE {budget:.2f} ({tried})"
