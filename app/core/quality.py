"""Automatic "just enough" settings: ``spectracad render --quality auto --target-de 1.0``.

For the view at hand (its scene, materials, lights and illuminants) :func:`choose` renders a
small probe of the same view with each candidate setting of each knob, cheapest first, and
keeps the cheapest one whose ΔE00 against the probe's *converged* render (every knob at its
finest setting) stays within that knob's share of the target. Knobs and candidates are the
registry :data:`KNOBS`.

The samples per pixel (``spp``) come from one accumulation: the converged probe renders its
passes once, progressively, and the mean after k passes is the k-pass render exactly (pass p
has the same pixel jitter and light samples whatever the count), so each candidate k costs a
relight, not a ray cast (:func:`spp_errors`). The converged count depends on the lights
(:func:`converged_spp`).

The other knobs are judged at one pass: each candidate's probe is derived from the converged
one's first pass with that knob alone changed (the other knobs converged), against that
converged first pass: both see the same pixel centres and light samples, so what differs is
the knob. The probes share the scene, meshes, BVH and stage outputs
(:meth:`app.core.pipeline.Pipeline.derive`), so only the stages the knob feeds re-run
(:data:`STAGE`): a chord-error candidate is tessellated and ray cast once, the interpolation
is judged by re-shading the converged probe's G-buffer, and the wavelength step (20/10/5 nm
against 1 nm) by relighting its band images. The combined figure renders every pick together
(the chosen passes included) against the converged probe with all its passes. The result
says what it chose and why, e.g. "10 nm is enough for D65" or "FL11 needs 5 nm", with the
figures measured.

What the target bounds: the error the chosen settings add over the converged product. The
product's own floor (band model, estimation) is not seen here; the bench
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

#: knob (RenderSettings field) -> candidates, cheapest first; the last one is the finest, the
#: converged one (the converged spp follows the lights: :func:`converged`).
KNOBS = {
    "pixel_fraction": (8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1),
    "interpolation": ("nearest", "multilinear"),
    "wavelength_step": (20.0, 10.0, 5.0, 1.0),
    "spp": (1, 2, 4, 8, 16, 32, 64, 128, 256),  # converged: 64 or 256 (:func:`converged_spp`)
    # no cheaper candidate: off saves ~5 % of the ray cast's CPU time (its retries of blocked
    # shadow rays, docs/bench/README.md) and the flat triangles' black terminator is an error
    # no budget should buy
    "terminator": (True,),
}
#: knob -> the first stage it changes; a probe with it changed re-runs that stage and the
#: later ones only (geometry: tessellation and ray cast; shade: the BRDF lookup on the
#: converged probe's G-buffer; relight: the converged probe's band images relit; passes:
#: the mean of the converged probe's first k passes, from its one accumulation)
STAGE = {"pixel_fraction": "geometry", "interpolation": "shade", "wavelength_step": "relight",
         "spp": "passes", "terminator": "geometry"}
GEOMETRY_KNOBS = tuple(k for k, v in STAGE.items() if v == "geometry")
#: knobs judged by relighting the converged probe (no ray cast, no shading)
RELIGHT_KNOBS = tuple(k for k, v in STAGE.items() if v == "relight")
#: the probe's converged passes: with a sampled light (area light, environment) in the view,
#: and with directional and point lights only (see :func:`converged_spp`)
CONVERGED_SPP = {"sampled": 256, "sharp": 64}
#: light kinds sampled once per pass (``LightSpec.kind``)
SAMPLED_KINDS = frozenset(cls.kind for cls in cad.SAMPLED_LIGHTS)
#: the render grid step without --quality auto (nm)
DEFAULT_STEP_NM = DEFAULT_WAVELENGTH_STEP
#: fraction of the target each knob may use (the knobs' errors add up; set with 3 knobs, kept
#: with the fourth: the combined figure, which every choice reports, stays within the target
#: on the test and bench scenes)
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
    The lights are the view's :func:`lit_sources` (unless ``lights`` is given).
    ``mesh_cache``: shared by the probes of one choice (default: a new
    :func:`probe_mesh_cache`).
    """
    s = pipe.settings
    height = max(2, round(width * s.height / s.width))
    changes["pixel_fraction"] = changes.get("pixel_fraction", s.pixel_fraction) * (width / s.width)
    changes.setdefault("lights", lit_sources(s))
    cache = probe_mesh_cache() if mesh_cache is None else mesh_cache
    probe = pipe.derive(mesh_cache=cache, width=width, height=height, **changes)
    probe.set_camera(pipe.camera())
    return probe


def lit_sources(settings) -> tuple:
    """The view's lights that feed a switched-on group (all of them if none does).

    A group of factor 0 adds nothing to the XYZ, so a probe without its lights renders the
    same image with fewer shadow rays and band images: a textile booth with one tube of four
    on ray-casts and shades one light per pass instead of four.
    """
    scale = settings.lights.scale_of
    on = tuple(spec for spec in settings.lights if any(scale(g) > 0 for g in spec.groups))
    return on or settings.lights.sources


def white_XYZ(pipe) -> np.ndarray:
    """XYZ of the perfect white under the view's illuminant, at its exposure (the ΔE00 white)."""
    return settings_white_XYZ(pipe.settings)


def settings_white_XYZ(settings) -> np.ndarray:
    """(3,) XYZ of the perfect white under ``settings``' illuminant at its exposure (0–100·exposure)."""
    wl = spectral.WAVELENGTHS
    S = spectral.illuminant(settings.illuminant, wl)
    return np.asarray(colorimetry.illuminant_white_XYZ(S, wl), float) * settings.exposure


def mean_de(XYZ, hit, ref_XYZ, ref_hit, white) -> float:
    """Mean ΔE00 over the pixels both images hit (0 when they share none)."""
    mask = hit & ref_hit
    if not mask.any():
        return 0.0
    return float(np.mean(colorimetry.delta_E00_XYZ(XYZ[mask], ref_XYZ[mask], white)))


def knob_in_probe(name: str, value, scale: float):
    """A knob's value as a probe setting (chord errors are in pixels: scaled to the probe's)."""
    return value * scale if name == "pixel_fraction" else value


def converged_spp(settings) -> int:
    """The probe's converged pass count for the view's lit lights (:func:`lit_sources`).

    :data:`CONVERGED_SPP` ``["sampled"]`` (256) when an area light or an environment is lit,
    else ``["sharp"]`` (64). Each is the count whose render is within about 0.07 mean ΔE00 of
    1024 passes on the demo part (160-pixel probe): 0.067 at 256 passes in the ISO 3664 P1
    booth (0.145 at 128, 0.22 at 64) and 0.064 at 64 passes under a directional light (0.018
    at 256): a quarter of the budget at target 1 (:data:`SHARE`), so the reference's own
    error barely moves the figures of the candidates just below it. Directional and point
    lights need no light samples (the passes only anti-alias), so the same residual comes 4×
    cheaper. The cost is the probe's passes: about 20 ms each in the booth and 10 ms under a
    directional light (160 × 120, 2 cores).
    """
    sampled = any(spec.kind in SAMPLED_KINDS for spec in lit_sources(settings))
    return CONVERGED_SPP["sampled" if sampled else "sharp"]


def converged(settings) -> dict:
    """Every knob at its finest setting for a view: the last candidate, the passes by the lights."""
    return {**{k: v[-1] for k, v in KNOBS.items()}, "spp": converged_spp(settings)}


def spp_errors(probe, white) -> tuple[dict, object]:
    """({k: (ΔE, ms)} for each spp candidate below the probe's ``spp``, the converged frame).

    One accumulation: the probe renders its ``settings.spp`` passes once, progressively
    (:meth:`~app.core.pipeline.Pipeline.render` with ``passes=k``, which keeps the passes
    done), and the mean after k passes is judged against the mean of all of them. Pass p has
    the same pixel jitter and light samples whatever the pass count, so that mean is the
    k-pass render exactly: no candidate is ray cast apart (``probe.counters["raycast"]``
    grows by ``spp``, the first pass's G-buffer included). ms: the ray casts and shading of the
    first k passes (what a k-pass probe costs once its mesh and BVH are built).

    The probe is smaller than the view, and that biases the figure up (conservative: it
    never picks fewer passes than the view needs). The error of k passes has two parts.
    The light samples (a pass sees one point of each area light: soft shadows, highlights)
    err by the same amount at any resolution, since every pixel sees the same samples; the
    probe measures that part as the view would (demo part in the P1 booth, 64 passes
    against 256: ΔE 0.185 at 160 pixels wide, 0.172 at 640). Edge aliasing errs only in the
    pixels an edge crosses, each by about the same amount at any resolution, but those
    pixels are a share of the image that falls as 1/width, so the probe over-states that
    part by view width / probe width (demo under a directional light, 1 pass against 64:
    ΔE 0.64 at 160 wide, 0.34 at 320, 0.21 at 640). Under area lights the first part
    dominates and the bias is small; under directional lights only, the choice on edges is
    up to view/probe times stricter than the view needs.
    """
    counts = [k for k in KNOBS["spp"] if k < probe.settings.spp]
    return _pass_errors(probe, white, counts)


def _pass_errors(probe, white, counts) -> tuple[dict, object]:
    ms, means = 0.0, {}
    for k in counts:
        frame = probe.render(passes=k)
        ms += frame.timings.get("raycast", 0.0) + frame.timings.get("shade", 0.0)  # this call's passes
        means[k] = (frame.XYZ, frame.hit, ms)
    ref = probe.render()
    return {k: (mean_de(XYZ, hit, ref.XYZ, ref.hit, white), ms)
            for k, (XYZ, hit, ms) in means.items()}, ref


def _tried(name: str, one, ref1, passes: dict, white, scale: float):
    """(candidate, ΔE, ms, probe), cheapest first and lazily (the caller stops at the first
    within budget): the pass counts from ``passes``, the others rendered from ``one``."""
    if STAGE[name] == "passes":
        yield from ((k, de, ms, None) for k, (de, ms) in passes.items())
        return
    base = one
    for value in KNOBS[name][:-1]:
        t0 = time.perf_counter()
        probe = base = base.derive(**{name: knob_in_probe(name, value, scale)})
        frame = probe.render()
        de = mean_de(frame.XYZ, frame.hit, ref1.XYZ, ref1.hit, white)
        yield value, de, (time.perf_counter() - t0) * 1e3, probe


def _knob_errors(ref_probe, white, scale: float, budget: float, finest: dict,
                 keep=()) -> tuple[dict, dict, dict, object]:
    """Per knob: {candidate: (ΔE, ms)} until the first one within budget; the picks; the
    probes; the converged render.

    The spp candidates come from the converged probe's one accumulation (:func:`spp_errors`).
    The other knobs are judged at one pass: each candidate is a one-pass probe derived from
    the converged probe (or from the knob's previous candidate, itself derived so) with that
    knob alone changed, against the converged probe's first pass, so the other knobs stay
    converged and both renders see the same samples; the shared caches re-run only the
    stages the knob feeds (see :data:`STAGE`), and nothing when two chord errors fall on one
    mesh level. The ms are each probe's own render (what it re-ran). ``keep``: knobs not
    judged, picked at ``finest``'s value (the caller puts the view's there).
    """
    passes, ref = _pass_errors(ref_probe, white, ()) if "spp" in keep else spp_errors(ref_probe, white)
    one = ref_probe.derive(spp=1)  # the converged first pass (its G-buffer shared)
    ref1 = one.render()
    figures, picks, probes = {}, {}, {}
    for name in KNOBS:
        figures[name], picks[name] = {}, finest[name]
        if name in keep:
            continue
        for value, de, ms, probe in _tried(name, one, ref1, passes, white, scale):
            figures[name][value] = (de, ms)
            if probe is not None:
                probes[name, value] = probe
            if de <= budget:
                picks[name] = value
                break
    return figures, picks, probes, ref


def _chosen_render(ref_probe, picks: dict, probes: dict, scale: float):
    """The probe render at every pick (the chosen passes included), derived from the probe of
    the geometry pick (if one was tried) so that its mesh, BVH and first-pass G-buffer are
    reused; the cache keys keep it exact."""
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
           mesh_cache=None, keep=()) -> QualityChoice:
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
    keep : knobs of :data:`KNOBS` not to choose (a user's explicit ``--spp``): the view's
        values are kept, left out of ``changes`` and used in the combined figure.
    """
    if not np.isfinite(target_de) or target_de <= 0:
        raise ValueError(f"--target-de must be a positive number, got {target_de}")
    unknown = sorted(set(keep) - set(KNOBS))
    if unknown:
        raise ValueError(f"keep: unknown knobs {unknown}; knobs: {', '.join(KNOBS)}")
    t0 = time.perf_counter()
    width = min(int(probe_width or PROBE_WIDTH), pipe.settings.width)
    scale = width / pipe.settings.width  # chord error in probe pixels = final pixels × scale
    white, budget = white_XYZ(pipe), SHARE * target_de
    cache = _PROBE_MESHES if mesh_cache is None else mesh_cache
    finest = converged(pipe.settings)
    ref_probe = probe_pipeline(pipe, width, cache, **finest)
    picks_of_kept = {k: getattr(pipe.settings, k) for k in keep}
    figures, picks, probes, ref = _knob_errors(ref_probe, white, scale, budget,
                                               {**finest, **picks_of_kept}, keep)
    chosen = _chosen_render(ref_probe, picks, probes, scale)
    combined = mean_de(chosen.XYZ, chosen.hit, ref.XYZ, ref.hit, white)
    reasons = [f"{k} = {picks[k]}: kept as set (not chosen)" if k in keep else
               _knob_reason(k, picks[k], figures[k], budget, ref_probe, finest[k]) for k in KNOBS]
    reasons.append(f"combined: ΔE {combined:.2f} over the converged probe render "
                   f"(target {target_de:g}, {width}×{ref.hit.shape[0]} probe, "
                   f"{ref_probe.settings.spp} passes)")
    changes = {k: v for k, v in picks.items() if k not in keep}
    return QualityChoice(changes, reasons, figures, picks["wavelength_step"], combined,
                         time.perf_counter() - t0)


def _knob_reason(name: str, pick, figures: dict, budget: float, pipe=None, finest=None) -> str:
    if name == "wavelength_step":
        errors = {s: de for s, (de, _) in figures.items()}
        return step_reason(errors, budget, _illuminant_label(pipe))[1]
    tried = ", ".join(f"{v:g}: ΔE {de:.2f}" if isinstance(v, float) else f"{v}: ΔE {de:.2f}"
                      for v, (de, _) in figures.items())
    last = KNOBS[name][-1] if finest is None else finest
    against = f" against {last} passes" if STAGE[name] == "passes" else ""
    if len(KNOBS[name]) == 1:
        return (f"{name} = {pick}: not traded for time (off saves ~5 % of the ray cast and "
                "blackens the terminator of curved parts)")
    if pick == last:
        return f"{name} = {pick}: every cheaper setting exceeds ΔE {budget:.2f}{against} ({tried})"
    return f"{name} = {pick}: the cheapest within ΔE {budget:.2f}{against} ({tried})"
