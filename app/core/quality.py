"""Automatic "just enough" settings: ``spectracad render --quality auto --target-de 1.0``.

For the view at hand (its scene, materials, lights and illuminants) :func:`choose` renders a
small probe of the same view with each candidate setting of each knob, cheapest first, and
keeps the cheapest one whose ΔE00 against the probe's *converged* render (every knob at its
finest setting) stays within that knob's share of the target. Knobs and candidates are the
registry :data:`KNOBS`. Each candidate's probe is derived from the converged one with that
knob alone changed (the other knobs converged), sharing its scene, meshes, BVH and stage
outputs (:meth:`app.core.pipeline.Pipeline.derive`), so only the stages the knob feeds re-run
(:data:`STAGE`): a chord-error candidate is tessellated and ray cast once, the interpolation
is judged by re-shading the converged probe's G-buffer, and the wavelength step (20/10/5 nm
against 1 nm) by relighting its band images. The result says what it chose and why, e.g.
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

import cad
import spectral
from app.core.settings import DEFAULT_WAVELENGTH_STEP
from spectral import colorimetry

#: knob (RenderSettings field) -> candidates, cheapest first; the last one is the converged one.
KNOBS = {
    "pixel_fraction": (8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1),
    "interpolation": ("nearest", "multilinear"),
    "wavelength_step": (20.0, 10.0, 5.0, 1.0),
}
#: knob -> the first stage it changes; a probe with it changed re-runs that stage and the
#: later ones only (geometry: tessellation and ray cast; shade: the BRDF lookup on the
#: converged probe's G-buffer; relight: the converged probe's band images relit)
STAGE = {"pixel_fraction": "geometry", "interpolation": "shade", "wavelength_step": "relight"}
GEOMETRY_KNOBS = tuple(k for k, v in STAGE.items() if v == "geometry")
#: knobs judged by relighting the converged probe (no ray cast, no shading)
RELIGHT_KNOBS = tuple(k for k, v in STAGE.items() if v == "relight")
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


def probe_mesh_cache():
    """A mesh cache for the probes of a choice: every level a choice can visit fits
    (with the view's 4 levels the converged mesh would be dropped while the chord-error
    candidates are tried, and re-tessellated for the re-shaded and the chosen probes)."""
    return cad.MeshCache(max_levels=len(KNOBS["pixel_fraction"]) + 1)


def probe_pipeline(pipe, width: int, mesh_cache=None, **changes):
    """A ``width``-pixel probe of ``pipe``'s view (scene shared, ``pipe`` not changed).

    ``pixel_fraction`` (given, else the view's) is in the view's pixels and scaled here to
    the probe's, so the probe gets the mesh (deflection level) the full view would get.
    ``mesh_cache``: shared by the probes of one choice (default: a new
    :func:`probe_mesh_cache`).
    """
    s = pipe.settings
    height = max(2, round(width * s.height / s.width))
    changes["pixel_fraction"] = changes.get("pixel_fraction", s.pixel_fraction) * (width / s.width)
    cache = probe_mesh_cache() if mesh_cache is None else mesh_cache
    probe = pipe.derive(mesh_cache=cache, width=width, height=height, **changes)
    probe.set_camera(pipe.camera())
    return probe


def white_XYZ(pipe) -> np.ndarray:
    """XYZ of the perfect white under the view's illuminant, at its exposure (the ΔE00 white)."""
    wl = spectral.WAVELENGTHS
    S = spectral.illuminant(pipe.settings.illuminant, wl)
    return np.asarray(colorimetry.illuminant_white_XYZ(S, wl), float) * pipe.settings.exposure


def mean_de(XYZ, hit, ref_XYZ, ref_hit, white) -> float:
    """Mean ΔE00 over the pixels both images hit (0 when they share none)."""
    mask = hit & ref_hit
    if not mask.any():
        return 0.0
    return float(np.mean(colorimetry.delta_E00_XYZ(XYZ[mask], ref_XYZ[mask], white)))


def knob_in_probe(name: str, value, scale: float):
    """A knob's value as a probe setting (chord errors are in pixels: scaled to the probe's)."""
    return value * scale if name == "pixel_fraction" else value


def _knob_errors(ref_probe, ref, white, scale: float, budget: float) -> tuple[dict, dict, dict]:
    """Per knob: {candidate: (ΔE, ms)} until the first one within budget; the picks; the probes.

    Each candidate is a probe derived from the converged one (or from the knob's previous
    candidate, itself derived so) with that knob alone changed, so the other knobs stay
    converged; the shared caches re-run only the stages the knob feeds (see :data:`STAGE`),
    and nothing when two chord errors fall on one mesh level. The ms are each probe's own
    render (what it re-ran).
    """
    figures, picks, probes = {}, {}, {}
    for name, candidates in KNOBS.items():
        figures[name] = {}
        picks[name] = candidates[-1]
        base = ref_probe
        for value in candidates[:-1]:
            t0 = time.perf_counter()
            probe = base = base.derive(**{name: knob_in_probe(name, value, scale)})
            frame = probe.render()
            de = mean_de(frame.XYZ, frame.hit, ref.XYZ, ref.hit, white)
            figures[name][value] = (de, (time.perf_counter() - t0) * 1e3)
            probes[name, value] = probe
            if de <= budget:
                picks[name] = value
                break
    return figures, picks, probes


def _chosen_render(ref_probe, picks: dict, probes: dict, scale: float):
    """The probe render at every pick, derived from the probe of the geometry pick (if one was
    tried) so that its mesh, BVH and G-buffer are reused; the cache keys keep it exact."""
    base = ref_probe
    for name in GEOMETRY_KNOBS:
        base = probes.get((name, picks[name]), base)
    return base.derive(**{k: knob_in_probe(k, v, scale) for k, v in picks.items()}).render()


def step_errors(probe, white) -> dict:
    """ΔE00 (mean over hit pixels) of the probe relit at each candidate step against 1 nm.

    Relight only: pipelines derived from ``probe`` share its G-buffer and band images;
    ``probe`` itself is not changed.
    """
    steps = KNOBS["wavelength_step"]
    probe.render()  # its caches are what the derived probes share
    ref = probe.derive(wavelength_step=steps[-1]).render()
    return {step: mean_de(probe.derive(wavelength_step=step).render().XYZ, ref.hit, ref.XYZ,
                          ref.hit, white) for step in steps[:-1]}


def _illuminant_label(pipe) -> str:
    s = pipe.settings
    specs = (pipe.illuminant_of(g) for g in pipe.light_groups())
    names = dict.fromkeys(getattr(spec, "name", str(spec)) for spec in specs)  # sampled SPDs: their name
    return " + ".join(names) or s.illuminant


def step_reason(errors: dict, budget: float, illuminant: str) -> tuple[float, str]:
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


#: the probes' meshes, kept for the next choice on the same scene (the GUI chooses again after
#: each change of illuminant or material): weakly keyed by scene, dropped with it
_PROBE_MESHES = probe_mesh_cache()


def choose(pipe, target_de: float = 1.0, probe_width: int | None = None,
           mesh_cache=None) -> QualityChoice:
    """Cheapest settings whose added error stays within ``target_de`` (ΔE00, mean) for ``pipe``.

    Parameters
    ----------
    pipe : app.core.pipeline.Pipeline, the view to render (not modified).
    target_de : mean ΔE00 budget over the converged render of the same view.
    probe_width : width of the probe renders, pixels (default :data:`PROBE_WIDTH`); the chord
        error is scaled so that the probe's mesh is the one the full view would get.
    mesh_cache : cad.MeshCache the probes share (default: one kept across choices, so a
        choice on a scene already probed tessellates nothing; pass a new
        :func:`probe_mesh_cache` for a cold choice).
    """
    if not np.isfinite(target_de) or target_de <= 0:
        raise ValueError(f"--target-de must be a positive number, got {target_de}")
    t0 = time.perf_counter()
    width = min(int(probe_width or PROBE_WIDTH), pipe.settings.width)
    scale = width / pipe.settings.width  # chord error in probe pixels = final pixels × scale
    white, budget = white_XYZ(pipe), SHARE * target_de
    cache = _PROBE_MESHES if mesh_cache is None else mesh_cache
    ref_probe = probe_pipeline(pipe, width, cache, **{k: v[-1] for k, v in KNOBS.items()})
    ref = ref_probe.render()
    figures, picks, probes = _knob_errors(ref_probe, ref, white, scale, budget)
    chosen = _chosen_render(ref_probe, picks, probes, scale)
    combined = mean_de(chosen.XYZ, chosen.hit, ref.XYZ, ref.hit, white)
    reasons = [_knob_reason(k, picks[k], figures[k], budget, pipe) for k in KNOBS]
    reasons.append(f"combined: ΔE {combined:.2f} over the converged probe render "
                   f"(target {target_de:g}, {width}×{ref.hit.shape[0]} probe)")
    return QualityChoice(dict(picks), reasons, figures, picks["wavelength_step"], combined,
                         time.perf_counter() - t0)


def _knob_reason(name: str, pick, figures: dict, budget: float, pipe=None) -> str:
    if name == "wavelength_step":
        errors = {s: de for s, (de, _) in figures.items()}
        return step_reason(errors, budget, _illuminant_label(pipe))[1]
    tried = ", ".join(f"{v:g}: ΔE {de:.2f}" if isinstance(v, float) else f"{v}: ΔE {de:.2f}"
                      for v, (de, _) in figures.items())
    last = KNOBS[name][-1]
    if pick == last:
        return f"{name} = {pick}: every cheaper setting exceeds ΔE {budget:.2f} ({tried})"
    return f"{name} = {pick}: the cheapest within ΔE {budget:.2f} ({tried})"
