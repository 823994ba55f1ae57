"""Ours versus Mitsuba 3 on the same scene (issue 7, §1 and §6). Benchmark-only dependency.

Install: ``pip install mitsuba`` (the ``bench`` extra) and, for ``llvm_ad_spectral``, Debian's
``apt-get install -y libllvm19``; :func:`mitsuba` sets ``DRJIT_LIBLLVM_PATH`` to
``/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1`` when that file exists (otherwise it falls back
to ``scalar_spectral``). The booth scene (two area lights, a floor) is
:mod:`bench.accuracy.booth_compare`, which reuses the helpers here.

Both systems see the same mesh (our tessellation exported as PLY with its vertex normals),
camera (vertical field of view), directional light, illuminant SPD (D65 at 5 nm) and
material: a Mitsuba ``roughplastic`` with a spectral diffuse reflectance. Ours gets that
material the way a user would, *measured*: :class:`MitsubaSample` is a virtual sample whose
BRDF calls Mitsuba's own ``BSDF.eval``, tabulated through the default band model on an
isotropic 5° grid (a noise-free simulated rig run) and rendered by the product pipeline.

Figures: ΔE00 (ours vs Mitsuba at ``spp_quality`` samples, interior pixels both hit), frame
time ours / Mitsuba direct integrator at 1 spp, relight time ours / Mitsuba re-render.
Mitsuba's XYZ film gives Y = ∫ȳ L / ∫ȳ; ours puts a white diffuser facing a unit light at
Y = 100, so Mitsuba's XYZ is scaled by 100 π ∫ȳ / ∫ȳ S (S the irradiance SPD).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

import spectral
from spectral import colorimetry

LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"
SOAP_BOX = Path(__file__).resolve().parents[2] / "tests" / "data" / "cad" / "ec_soapbox-A.stp"
ALPHA = 0.2
WL = spectral.WAVELENGTHS


def mitsuba(variant: str | None = None):
    """Import Mitsuba with ``llvm_ad_spectral`` (``scalar_spectral`` if LLVM is missing)."""
    if os.path.exists(LLVM):
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", LLVM)
    import mitsuba as mi

    for v in ([variant] if variant else ["llvm_ad_spectral", "scalar_spectral"]):
        try:
            mi.set_variant(v)
            return mi
        except (ImportError, AttributeError, RuntimeError):
            continue
    raise ImportError("no spectral Mitsuba variant available")


def reflectance(wl) -> np.ndarray:
    """The plastic's diffuse reflectance: a saturated blue (as spectral.analytic.GlossyPlastic)."""
    from spectral.brdf.analytic import sigmoid_spectrum

    return sigmoid_spectrum(np.asarray(wl, float), 0.55, 0.05, 505.0, 18.0)


def spectrum_dict(values) -> dict:
    """A Mitsuba spectrum plugin dict from values on :data:`WL`."""
    return {"type": "spectrum",
            "value": [(float(w), float(v)) for w, v in zip(WL, values, strict=True)]}


def bsdf_dict() -> dict:
    return {"type": "roughplastic", "distribution": "ggx", "alpha": ALPHA, "int_ior": 1.5,
            "diffuse_reflectance": spectrum_dict(reflectance(WL))}


class MitsubaSample:
    """Virtual sample: f(wi, wo, λ) = Mitsuba ``eval(wi=wo_ours, wo=wi_ours)`` / cos θ_light."""

    def __init__(self, mi, bsdf=None):
        self.mi = mi
        self.bsdf = bsdf or mi.load_dict(bsdf_dict())

    def _eval4(self, wi, wo, lam4) -> np.ndarray:
        import drjit as dr

        mi, n = self.mi, wi.shape[0]
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.sh_frame = mi.Frame3f(mi.Normal3f(0.0, 0.0, 1.0))
        si.wi = mi.Vector3f(*(wo[:, k].copy() for k in range(3)))  # Mitsuba: wi = to the viewer
        si.wavelengths = mi.Spectrum(*(np.full(n, lam) for lam in lam4))
        v = self.bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(*(wi[:, k].copy() for k in range(3))))
        return np.array(v).reshape(4, n).T

    def brdf(self, wi, wo, wavelengths) -> np.ndarray:
        wi, wo = (np.asarray(a, float).reshape(-1, 3) for a in np.broadcast_arrays(wi, wo))
        wl = np.asarray(wavelengths, float)
        pad = np.concatenate([wl, np.full((-wl.size) % 4, wl[-1])])
        f = np.concatenate([self._eval4(wi, wo, pad[k:k + 4]) for k in range(0, pad.size, 4)], 1)
        cos_i = wi[:, 2:3]
        f = np.where(cos_i > 1e-6, f[:, :wl.size] / np.maximum(cos_i, 1e-6), 0.0)
        return f


def measured_material(sample, step_deg: float = 5.0):
    """The sample tabulated through the default band model (c = H (f cos θi)) as a MeasuredBRDF."""
    from spectral.brdf.grid import AngleGrid

    bands = spectral.BandModel.default()
    grid = AngleGrid.isotropic3d(step_deg)
    signals = spectral.AnalyticMaterial(sample.brdf, bands).evaluate(*grid.nodes())
    return spectral.MeasuredBRDF(
        signals=signals.astype(np.float32), grid=grid, band_wavelengths=bands.wavelengths,
        H=bands.H, band_centers_nm=bands.centers_nm, isotropic=True, reciprocal=True,
        name="mitsuba-roughplastic",
        provenance={"source": "mitsuba roughplastic via BSDF.eval", "alpha": ALPHA})


def write_ply(mesh, path: Path) -> None:
    """Binary little-endian PLY: float positions and vertex normals, int triangles."""
    v = np.hstack([mesh.vertices, mesh.normals]).astype("<f4")
    head = ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\n"
            f"element face {mesh.n_triangles}\n"
            "property list uchar int vertex_indices\nend_header\n")
    faces = np.zeros(mesh.n_triangles, dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"], faces["i"] = 3, mesh.triangles
    with open(path, "wb") as fh:
        fh.write(head.encode("ascii"))
        fh.write(v.tobytes())
        fh.write(faces.tobytes())


def sensor_dict(mi, camera, spp: int, pixel_format: str = "xyza") -> dict:
    """Mitsuba's perspective sensor for our camera (box filter, independent sampler)."""
    return {"type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(map(float, camera.eye)), target=list(map(float, camera.target)),
                up=list(map(float, camera.up))),
            "film": {"type": "hdrfilm", "width": camera.width, "height": camera.height,
                     "pixel_format": pixel_format, "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": spp}}


def scene_dict(mi, ply: Path, camera, light, spp: int) -> dict:
    S = spectral.illuminant("D65", WL)
    return {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": sensor_dict(mi, camera, spp),
        "shape": {"type": "ply", "filename": str(ply), "bsdf": bsdf_dict()},
        "light": {"type": "directional", "direction": list(map(float, light.direction)),
                  "irradiance": spectrum_dict(S)},
    }


def render_timed(mi, scene, spp: int | None = None) -> tuple[np.ndarray, float]:
    t0 = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp) if spp else mi.render(scene))
    return img, (time.perf_counter() - t0) * 1e3


def mitsuba_scale(illuminant: str = "D65") -> float:
    """Factor from Mitsuba's spectral XYZ film (lit by ``illuminant`` at its registry scale,
    unit irradiance) to our XYZ (a white diffuser facing a unit light at Y = 100):
    100 π ∫ȳ / ∫ȳ S on a 1 nm grid (Mitsuba's film divides by ∫ȳ = 106.857)."""
    wl = spectral.make_grid(380.0, 780.0, 1.0)
    A = colorimetry.cmfs(wl)
    S = spectral.illuminant(illuminant, wl)
    return float(100.0 * np.pi * A[:, 1].sum() / (A[:, 1] @ S))


def orient(ours_hit: np.ndarray, alpha: np.ndarray) -> tuple[bool, float]:
    """Whether Mitsuba's image is mirrored left-right relative to ours (overlap decides)."""
    m = alpha > 0.5
    same, flip = (ours_hit & m).sum(), (ours_hit & m[:, ::-1]).sum()
    return bool(flip > same), float(max(same, flip) / max(ours_hit.sum(), 1))


def erode(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    out[1:] &= mask[:-1]
    out[:-1] &= mask[1:]
    out[:, 1:] &= mask[:, :-1]
    out[:, :-1] &= mask[:, 1:]
    return out


def _delta(frame, img, mask, flip) -> tuple[np.ndarray, float]:
    img = img[:, ::-1] if flip else img
    XYZ_mi = img[..., :3] * mitsuba_scale()
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("D65", WL), WL)
    d = colorimetry.delta_E00_XYZ(frame.XYZ[mask].astype(float), XYZ_mi[mask], white)
    ratio_Y = float(np.median(frame.XYZ[mask][:, 1] / np.maximum(XYZ_mi[mask][:, 1], 1e-9)))
    return d, ratio_Y


def _ours_timed(pipe, repeats: int) -> tuple[list, object]:
    """Wall times (ms) of ``repeats`` new frames (ray casting onwards, mesh and BVH kept)."""
    frame, ms = None, []
    for _ in range(repeats):
        pipe._cache.clear()
        t0 = time.perf_counter()
        frame = pipe.render()
        ms.append((time.perf_counter() - t0) * 1e3)
    return ms, frame


def _prepare(tmp: Path, size):
    """Mitsuba, our pipeline on the tabulated Mitsuba material (rendered once, cold) and
    Mitsuba's 1 spp scene (its JIT warmed up); the tabulation time in s."""
    from app.core.pipeline import Pipeline

    mi = mitsuba()
    t0 = time.perf_counter()
    mat = tmp / "mitsuba-roughplastic.h5"
    measured_material(MitsubaSample(mi)).save(mat)
    tab_s = time.perf_counter() - t0
    pipe = Pipeline.from_file(SOAP_BOX, size=size, material=str(mat), illuminant="D65")
    pipe.render()  # cold: tessellation, BVH, everything
    ply = tmp / "mesh.ply"
    write_ply(pipe._last_mesh, ply)
    scene = mi.load_dict(scene_dict(mi, ply, pipe.camera(), pipe.lights()[0], 1))
    render_timed(mi, scene)  # JIT warm-up
    return mi, pipe, scene, tab_s


def timing(size=(1024, 768), repeats: int = 5) -> dict:
    """Frame times only, ours and Mitsuba's 1 spp, interleaved in one run (no ΔE).

    Each round renders one new frame of ours, then one Mitsuba frame, so both see the
    same machine load; the ratio is of the medians.
    """
    with tempfile.TemporaryDirectory() as tmp:
        mi, pipe, scene, _ = _prepare(Path(tmp), size)
        ours_ms, mi_ms, frames = [], [], []
        for _ in range(repeats):
            ms, frame = _ours_timed(pipe, 1)
            ours_ms += ms
            frames.append(frame.timings)
            mi_ms.append(render_timed(mi, scene)[1])
            del frame
    ours, theirs = float(np.median(ours_ms)), float(np.median(mi_ms))
    stages = {k: float(np.median([t.get(k, np.nan) for t in frames])) for k in frames[-1]}
    return {"variant": mi.variant(), "size": list(size), "repeats": repeats,
            "load_average": os.getloadavg(), "ours_frame_ms": ours, "mitsuba_1spp_ms": theirs,
            "frame_ratio": ours / theirs, "ours_ms": ours_ms, "mitsuba_ms": mi_ms,
            "ours_median_stage_ms": stages}


def compare(size=(1024, 768), spp_quality: int = 256, repeats: int = 3) -> dict:
    """Render the soap box in both systems; ΔE00 and time ratios (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        mi, pipe, scene, tab_s = _prepare(Path(tmp), size)
        ours_ms, frame = _ours_timed(pipe, repeats)
        frame_timings = frame.timings
        relight_ms = []
        for ill in ("A", "D65") * ((repeats + 1) // 2):
            pipe.set_illuminant(ill)
            t0 = time.perf_counter()
            frame = pipe.render()
            relight_ms.append((time.perf_counter() - t0) * 1e3)
        mi_ms = [render_timed(mi, scene)[1] for _ in range(repeats)]
        low, _ = render_timed(mi, scene, spp=max(1, spp_quality // 4))
        img, mi_q_ms = render_timed(mi, scene, spp=spp_quality)
    flip, overlap = orient(frame.hit, img[..., 3])
    mask = erode(frame.hit & (img[..., 3] > 0.999))
    d, ratio_Y = _delta(frame, img, mask, flip)
    d_low, _ = _delta(frame, low, mask, flip)
    # Mitsuba's colour noise falls as 1/√spp: ΔE(n) ≈ a + b/√n, a = the systematic difference
    n_low = max(1, spp_quality // 4)
    b = (d_low.mean() - d.mean()) / (1 / np.sqrt(n_low) - 1 / np.sqrt(spp_quality))
    systematic = float(d.mean() - b / np.sqrt(spp_quality))
    ours, theirs = float(np.median(ours_ms)), float(np.median(mi_ms))
    return {"variant": mi.variant(), "mitsuba": mi.__version__, "size": list(size),
            "triangles": int(pipe._last_mesh.n_triangles), "bsdf": {"type": "roughplastic",
                                                                    "alpha": ALPHA},
            "dE00_mean": float(d.mean()), "dE00_p95": float(np.percentile(d, 95)),
            "pixels": int(mask.sum()), "spp_quality": spp_quality, "median_Y_ratio": ratio_Y,
            "dE00_mean_low_spp": float(d_low.mean()), "dE00_systematic": systematic,
            "mirrored": flip, "mask_overlap": overlap, "tabulate_s": tab_s,
            "ours_frame_ms": ours, "mitsuba_1spp_ms": theirs, "frame_ratio": ours / theirs,
            "ours_relight_ms": float(np.median(relight_ms)),
            "relight_ratio": float(np.median(relight_ms)) / theirs,
            "relight_stage_ratio": frame.timings.get("relight", float("nan")) / theirs,
            "mitsuba_quality_ms": mi_q_ms, "ours_frame_timings_ms": frame_timings,
            "ours_relight_timings_ms": frame.timings}


def main(argv=None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(description="Ours versus Mitsuba 3 on the soap box.")
    ap.add_argument("--quick", action="store_true", help="320×240, 64 spp reference")
    ap.add_argument("--timing-only", action="store_true",
                    help="frame times only (ours and Mitsuba 1 spp, interleaved), no ΔE")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    size = (320, 240) if args.quick else (1024, 768)
    if args.timing_only:
        res = timing(size, args.repeats or 5)
    else:
        res = compare(size, 64 if args.quick else 256, args.repeats or 3)
    print(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
