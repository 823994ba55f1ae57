"""Speed versus accuracy of every cheap knob, against the ground truth (issue 7, §2).

Each knob function takes a :class:`Context` (the demo view, its product render, the
reference images) and returns :class:`Point` s: the knob value, the time of the stages the
knob touches (ms, measured here, in this run) and ΔE00 mean / p95 against the reference.
Everything runs through the product's own functions (``app.core.stages``, ``spectral``); only
the reference is independent (:mod:`bench.accuracy.ground_truth`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

import spectral
from app.core import stages
from bench.accuracy import ground_truth as gt

#: Knob registry: name -> (function, title, x-axis label); filled by :func:`knob`.
KNOBS: dict = {}


@dataclass
class Point:
    """One setting of one knob: what it costs and how far it is from the reference."""

    label: str
    value: object
    ms: float
    mean: float
    p95: float
    default: bool = False
    extra: dict = field(default_factory=dict)
    group: str = ""  # series of the chart (its own Pareto front), e.g. the illuminant

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Context:
    """The bench view: pipeline at the default settings and its references.

    Two references per illuminant, both at 1 nm on a fine mesh: ``"box"`` averages
    ``supersample``² sub-pixels (the ground truth of a pixel); ``"centre"`` samples the pixel
    centre, as the product does, so that a knob's own error is not hidden under the
    sampling error every 1-spp render shares (used for every knob but resolution).
    """

    pipe: object
    gbuffers: dict  # "box" / "centre" -> reference G-buffer
    supersample: int
    quick: bool = True
    refs: dict = field(default_factory=dict)  # (kind, illuminant) -> gt.Reference

    def white(self, illuminant: str | None = None) -> np.ndarray:
        return gt.white_XYZ(self.pipe, illuminant)

    def reference(self, illuminant: str | None = None, kind: str = "centre") -> gt.Reference:
        illuminant = illuminant or self.pipe.settings.illuminant
        if (kind, illuminant) not in self.refs:
            ss = self.supersample if kind == "box" else 1
            self.refs[kind, illuminant] = gt.reference(
                self.pipe, supersample=ss, gbuffer=self.gbuffers[kind], illuminant=illuminant)
        return self.refs[kind, illuminant]

    def score(self, XYZ, illuminant: str | None = None, *, interior=True, hit=None,
              kind: str = "centre") -> dict:
        illuminant = illuminant or self.pipe.settings.illuminant
        if hit is None:
            hit = self.pipe.gbuffer().hit
        return gt.delta_E(XYZ, self.reference(illuminant, kind), self.white(illuminant),
                          interior=interior, hit=hit)


def knob(name: str, title: str, xlabel: str):
    def register(fn):
        KNOBS[name] = (fn, title, xlabel)
        return fn
    return register


def timed(fn, *args, repeat: int = 5, budget_ms: float = 300.0, **kwargs):
    """(result, best wall time in ms) of ``fn(*args, **kwargs)``: up to ``repeat`` calls while
    the calls so far took under ``budget_ms`` (shared machine: the best of a few is steadiest)."""
    best, spent, out = float("inf"), 0.0, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        ms = (time.perf_counter() - t0) * 1e3
        best, spent = min(best, ms), spent + ms
        if spent > budget_ms:
            break
    return out, best


def point(ctx, label, value, ms, XYZ, illuminant=None, default=False, group="", **kw) -> Point:
    st = ctx.score(XYZ, illuminant, **kw)
    return Point(label, value, ms, st["mean"], st["p95"], default,
                 {"max": st["max"], "nonfinite": st["nonfinite"]}, group)


# ---------------------------------------------------------------------- relight-side knobs
def _noise():
    return stages.noise_argument("camera")


def relight_on_grid(bands: dict, H, wl, illuminant: str, prior: str, noise, exposure: float,
                    estimator: str = "wiener") -> np.ndarray:
    """The product's relight (G on grid ``wl``, relight matrix, matmul) for a band model H."""
    G = spectral.estimation_matrix(estimator, H, prior=prior, noise=noise, wavelengths=wl)
    M = spectral.relight_matrix(G, spectral.illuminant(illuminant, wl), wl, exposure=exposure)
    return spectral.relight(bands, {g: M for g in bands})


@knob("wavelength_step", "Wavelength step (D65 and FL11)", "estimation + relight time (ms)")
def wavelength_step(ctx: Context) -> list[Point]:
    s, bands = ctx.pipe.settings, ctx.pipe.band_images()
    out = []
    for illum in ("D65", "FL11"):
        for step in (1.0, 5.0, 10.0, 20.0):
            wl = spectral.make_grid(380.0, 780.0, step)
            H = spectral.BandModel.default(wl).H
            XYZ, ms = timed(relight_on_grid, bands, H, wl, illum, s.prior, _noise(), s.exposure)
            out.append(point(ctx, f"{illum} {step:g} nm", {"illuminant": illum, "step_nm": step},
                             ms, XYZ, illum, default=(step == 5.0), group=illum))
    return out


@knob("bands", "Number of bands (16-band data through VMSC)", "estimation + relight time (ms)")
def n_bands(ctx: Context) -> list[Point]:
    s, bands, wl = ctx.pipe.settings, ctx.pipe.band_images(), spectral.WAVELENGTHS
    G_src = ctx.pipe.G()
    XYZ, ms = timed(relight_on_grid, bands, ctx.pipe.band_model().H, wl, s.illuminant, s.prior,
                    _noise(), s.exposure)
    out = [point(ctx, "16 native", {"n": 16, "vmsc": False}, ms, XYZ, default=True)]
    for n in (3, 4, 6, 8, 12, 16):
        H_v = spectral.BandModel.gaussian_set(n).H
        c_v = {g: spectral.vmsc.to_bands(H_v, G_src, b).astype(np.float32)
               for g, b in bands.items()}
        XYZ, ms = timed(relight_on_grid, c_v, H_v, wl, s.illuminant, s.prior, _noise(), s.exposure)
        out.append(point(ctx, f"{n}", {"n": n, "vmsc": True}, ms, XYZ))
    return out


@knob("prior_noise", "Estimation: prior, noise assumption, estimator",
      "estimation + relight time (ms)")
def prior_noise(ctx: Context) -> list[Point]:
    s, bands, wl = ctx.pipe.settings, ctx.pipe.band_images(), spectral.WAVELENGTHS
    H = ctx.pipe.band_model().H
    priors = ("ohta", "markov:0.99", "tcs") if ctx.quick else tuple(spectral.PRIORS)
    noises = (1e-6, "camera", 1e-3, 1e-2)
    out = []
    for prior in priors:
        for noise in noises:
            value = _noise() if noise == "camera" else noise
            XYZ, ms = timed(relight_on_grid, bands, H, wl, s.illuminant, prior, value, s.exposure)
            out.append(point(ctx, f"{prior}/{noise}", {"prior": prior, "noise": noise}, ms, XYZ,
                             default=(prior == s.prior and noise == s.noise), group=prior))
    for est in ("pinv", "tikhonov", "pca"):
        XYZ, ms = timed(relight_on_grid, bands, H, wl, s.illuminant, s.prior, _noise(),
                        s.exposure, estimator=est)
        out.append(point(ctx, est, {"estimator": est}, ms, XYZ, group="other estimators"))
    return out


@knob("display", "Six-primary conversion method and LUT size", "display conversion time (ms)")
def display(ctx: Context) -> list[Point]:
    from spectral.display import XYZ_to_display_signals, signals_to_XYZ

    pipe = ctx.pipe
    profile = stages.display_profile("six-primary")
    XYZ = pipe.render().XYZ
    hit = pipe.gbuffer().hit
    cases = [("spectral", None), ("matrix-switching", None)]
    cases += [("lut", n) for n in ((9, 17, 33) if ctx.quick else (9, 17, 33, 65))]
    out = []
    def run(method, size):
        kw = {"spectra": pipe.spectral_image()} if method == "spectral" else {}
        return XYZ_to_display_signals(XYZ, profile, method, lut_size=size or 33, **kw)

    for method, size in cases:
        extra = {}
        if method == "lut":  # build the table outside the timed call (it is cached per profile)
            _, extra["table_build_ms"] = timed(run, method, size, repeat=1)
        signals, ms = timed(run, method, size, repeat=1 if method != "lut" else 3)
        shown = signals_to_XYZ(signals, profile)
        p = point(ctx, method if size is None else f"lut {size}", {"method": method, "lut": size},
                  ms, shown, hit=hit, default=(method == "spectral"))
        # the display's own error: what it shows against the XYZ it was asked to show
        inside = hit & np.isfinite(shown).all(axis=-1)
        extra["vs_render_mean"] = float(np.mean(spectral.colorimetry.delta_E00_XYZ(
            shown[inside], XYZ[inside], ctx.white())))
        p.extra.update(extra)
        out.append(p)
    return out


# ---------------------------------------------------------------------- shading-side knobs
@knob("interpolation", "BRDF interpolation method", "shading time (ms)")
def interpolation(ctx: Context) -> list[Point]:
    pipe = ctx.pipe
    gb, mats = pipe.gbuffer(), pipe.materials()
    M = pipe.relight_matrices()
    out = []
    for method in spectral.INTERPOLATORS:
        bands, ms = timed(stages.shade, gb, mats, method)
        out.append(point(ctx, method, method, ms, spectral.relight(bands, M),
                         default=(method == pipe.settings.interpolation)))
    return out


def tabulated(material: str, step):
    """A bundled analytic material re-tabulated every ``step`` degrees through the default band
    model: the noise-free signal a simulated rig run would give (the rig simulator itself is
    too slow for a 5° full 4D plan inside ``--quick``). ``step`` "adaptive": isotropic
    materials on their adaptive half/difference grid (what the RGL importer does), the
    anisotropic ones on the 5° full grid (the adaptive grid is isotropic only)."""
    from resources.materials import make_materials as mm
    from spectral.brdf import adaptive_grid
    from spectral.brdf.grid import AngleGrid

    spec = mm.MATERIALS[material]
    bands = spectral.BandModel.default()
    source = spectral.AnalyticMaterial(spec.model, bands)
    if step == "adaptive" and spec.isotropic:
        grid, signals = adaptive_grid.tabulate(source.evaluate)
    else:
        step = 5.0 if step == "adaptive" else step
        grid = AngleGrid.isotropic3d(step) if spec.isotropic else AngleGrid.full4d(step)
        signals = source.evaluate(*grid.nodes())
    return spectral.MeasuredBRDF(
        signals=signals.astype(np.float32), grid=grid, band_wavelengths=bands.wavelengths,
        H=bands.H, band_centers_nm=bands.centers_nm, isotropic=spec.isotropic, reciprocal=True,
        name=f"{material}@{step}deg")


@knob("grid_step", "BRDF table angle step (tables re-tabulated from the virtual samples)",
      "shading time (ms)")
def grid_step(ctx: Context) -> list[Point]:
    pipe = ctx.pipe
    s, gb, M = pipe.settings, pipe.gbuffer(), pipe.relight_matrices()
    names = {p: s.material_map.get(p, s.material) for p in pipe.scene.part_names}
    bands, ms = timed(stages.shade, gb, pipe.materials(), s.interpolation)
    out = [point(ctx, "bundled", "bundled", ms, spectral.relight(bands, M), default=True)]
    for step in ("adaptive", 5.0, 10.0, 20.0, 30.0):
        t0 = time.perf_counter()
        cache = {m: tabulated(m, step) for m in set(names.values())}
        build_ms = (time.perf_counter() - t0) * 1e3
        mats = {p: cache[m] for p, m in names.items()}
        stages.shade(gb, mats, s.interpolation)  # builds the interpolators (cached per table)
        bands, ms = timed(stages.shade, gb, mats, s.interpolation)
        p = point(ctx, step if step == "adaptive" else f"{step:g}°", step, ms,
                  spectral.relight(bands, M))
        p.extra["tabulate_ms"] = build_ms
        p.extra["cells"] = {m: int(t.grid.size) for m, t in cache.items()}
        out.append(p)
    out.append(_rig_point(ctx, names, gb, M))
    return out


def _rig_point(ctx, names: dict, gb, M, step: float = 30.0) -> Point:
    """The satin body measured by the simulated rig (``spectracad measure --simulate``: noise,
    HDR, white calibration, reduction) at ``step``; 20° takes ~10 min here, so 30° only."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    from app.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "satin.h5"
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            main(["measure", "--simulate", "--sample", "red-satin", "--step", f"{step:g}",
                  "--bands", "all", "--out", str(out)])
        run_s = time.perf_counter() - t0
        measured = spectral.MeasuredBRDF.load(out)
    mats = {p: (measured if m == "red-satin" else stages.material(m)) for p, m in names.items()}
    bands, ms = timed(stages.shade, gb, mats, ctx.pipe.settings.interpolation)
    p = point(ctx, f"rig {step:g}° (satin)", f"rig {step:g}", ms, spectral.relight(bands, M),
              group="simulated rig run")
    p.extra["rig_run_s"] = run_s
    return p
