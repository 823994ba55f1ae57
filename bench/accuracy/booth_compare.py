"""Ours versus Mitsuba 3 in a light booth: two area lights (D65, A), a grey floor (issue 12).

Benchmark-only dependency (``pip install -e .[bench]``, i.e. ``pip install mitsuba``). The
``llvm_ad_spectral`` variant needs LLVM: ``apt-get install -y libllvm19`` and
``DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1`` (set here when the file
exists; without it :func:`bench.accuracy.mitsuba_compare.mitsuba` falls back to
``scalar_spectral``, much slower). Run ``python -m bench.accuracy.booth_compare``.

Scene, the same in both renderers:

* the part (the soap box, or the demo part) as our tessellation, exported as PLY with its
  vertex normals, in Mitsuba's ``roughplastic`` (GGX, α = 0.2, blue diffuse); ours renders
  that BSDF tabulated through the default band model
  (:func:`bench.accuracy.mitsuba_compare.measured_material`);
* the booth's floor (:func:`cad.with_floor`, a square under the part): ours a Lambertian grey
  of albedo :data:`FLOOR_ALBEDO` through the band model, Mitsuba a ``rectangle`` with a
  ``diffuse`` BSDF of the same reflectance;
* the booth's overhead diffuser (:func:`app.core.booths.diffuser`) split into two halves
  along x: the ``D65`` group (−x half) and the ``A`` group (+x half), one-sided Lambertian
  emitters facing down; Mitsuba ``area`` emitters on ``rectangle`` shapes;
* the camera of our iso view (vertical field of view, ``fov_axis: "y"``), a box filter.

Mitsuba integrates direct light only (``direct``, one emitter and one BSDF sample per pixel
sample, MIS), as we do (no bounce yet); emitters are hidden from the camera.

Radiance scale: our area light of radiance L (relative units) in group g lights a white
diffuser at Y = 100 · exposure · E, E = ∫ L cos θe cos θi / r² dA (a solid-angle integral,
so mm or m alike), each group's spectrum S_g normalised to its own luminance
(:func:`spectral.relight_matrix`). Mitsuba's emitter g therefore gets the spectral radiance
L · S_g(λ) · s_g / (100 π), s_g = 100 π ∫ȳ / ∫ȳ S_g (:func:`mitsuba_compare.mitsuba_scale`),
and its XYZ film (which divides by ∫ȳ) is multiplied by 100 π · exposure.

Figures per scene: ΔE00 mean/p95/max of ours (``spp_ours`` passes) against Mitsuba
(``spp_ref``), over interior pixels both see (part and floor, and each apart); Mitsuba's own
noise at ``spp_ref`` from a second seed (ΔE between the two seeds / √2); then mean ΔE00
against Mitsuba's reference versus wall time at 1, 2, 4, … spp for both (warm: mesh, BVH and
Mitsuba's kernels kept), the time each first reaches mean ΔE00 ≤ 1, and where one of our
passes spends its time (ray casting versus shading).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import spectral
from bench.accuracy.mitsuba_compare import (
    SOAP_BOX,
    MitsubaSample,
    bsdf_dict,
    erode,
    measured_material,
    mitsuba,
    mitsuba_scale,
    orient,
    spectrum_dict,
    write_ply,
)
from spectral import colorimetry

ROOT = Path(__file__).resolve().parents[2]
SCENES = {"soapbox": SOAP_BOX, "demo": ROOT / "resources" / "demo" / "demo_part.step"}
#: group -> (illuminant, irradiance its half of the diffuser would give at the part's top
#: centre if it were the whole diffuser; each half gives about half of that)
GROUPS = {"D65": ("D65", 1.0), "A": ("A", 0.7)}
FLOOR_ALBEDO = 0.5
EXPOSURE = 1.0
RESULTS = ROOT / "bench" / "results" / "booth_compare.json"
CHART = ROOT / "docs" / "bench" / "booth_compare.png"


# ---------------------------------------------------------------------- the scene, as data
def booth_lights(bounds) -> tuple:
    """The booth's diffuser split into two halves (−x: D65, +x: A) as rect :class:`LightSpec`."""
    from app.core.booths import diffuser, rect_irradiance_factor
    from app.core.settings import LightSpec

    centre, u, v, height = diffuser(bounds)
    side = float(np.linalg.norm(u))
    per_radiance = rect_irradiance_factor(side, side, height)
    half = np.asarray(v) / 2.0
    out = []
    for sign, (group, (_, irradiance)) in zip((-1.0, 1.0), GROUPS.items(), strict=True):
        c = np.asarray(centre) + sign * half / 2.0
        out.append(LightSpec("rect", tuple(map(float, c)), irradiance / per_radiance, group,
                             u=tuple(map(float, u)), v=tuple(map(float, half))))
    return tuple(out)


def rect_to_world(center, u, v) -> np.ndarray:
    """4×4 matrix taking Mitsuba's ``rectangle`` ([−1, 1]², normal +z) onto center + s u + t v
    (s, t in [−½, ½]) with its normal along u × v."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    n = np.cross(u, v)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = u / 2, v / 2, n / np.linalg.norm(n), center
    return M


def emitter_spectrum(illuminant: str, radiance: float) -> np.ndarray:
    """Mitsuba's spectral radiance on :data:`spectral.WAVELENGTHS` for our area light of
    ``radiance`` in a group lit by ``illuminant`` (see the module docstring)."""
    S = spectral.illuminant(illuminant, spectral.WAVELENGTHS)
    return radiance * S * mitsuba_scale(illuminant) / (100.0 * np.pi)


def floor_rect(mesh, floor_index: int) -> tuple[np.ndarray, float]:
    """(centre (3,), edge mm) of the floor part's square in ``mesh``."""
    tri = mesh.triangles[mesh.part_ids == floor_index]
    pts = mesh.vertices[np.unique(tri)]
    lo, hi = pts.min(0), pts.max(0)
    return (lo + hi) / 2.0, float(hi[0] - lo[0])


def part_only(mesh, floor_index: int):
    """The mesh's triangles without the floor (all vertices kept), for :func:`write_ply`."""
    tri = mesh.triangles[mesh.part_ids != floor_index]
    return SimpleNamespace(vertices=mesh.vertices, normals=mesh.normals, triangles=tri,
                           n_triangles=len(tri))


def scene_dict(ply: Path, floor, camera, lights, illuminants: dict, spp: int) -> dict:
    """Mitsuba's scene as plain data (``to_world`` as 4×4 arrays or a ``("look_at", …)`` tuple;
    :func:`load_scene` converts them): part, floor, two area lights, camera.

    ``floor``: (centre, edge) from :func:`floor_rect`; ``lights``: rect LightSpecs;
    ``illuminants``: group -> illuminant name.
    """
    centre, side = floor
    F = np.diag([side / 2, side / 2, 1.0, 1.0])
    F[:3, 3] = centre
    d = {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1,
                       "hide_emitters": True},
        "sensor": {"type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
                   "to_world": ("look_at", tuple(map(float, camera.eye)),
                                tuple(map(float, camera.target)), tuple(map(float, camera.up))),
                   "film": {"type": "hdrfilm", "width": camera.width, "height": camera.height,
                            "pixel_format": "xyza", "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "part": {"type": "ply", "filename": str(ply), "bsdf": bsdf_dict()},
        "floor": {"type": "rectangle", "to_world": F,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "spectrum",
                                                              "value": FLOOR_ALBEDO}}},
    }
    for spec in lights:
        L = emitter_spectrum(illuminants[spec.group], spec.intensity)
        d[f"light_{spec.group}"] = {"type": "rectangle",
                                    "to_world": rect_to_world(spec.vector, spec.u, spec.v),
                                    "emitter": {"type": "area", "radiance": spectrum_dict(L)}}
    return d


def _to_mitsuba(mi, value):
    if isinstance(value, dict):
        return {k: _to_mitsuba(mi, v) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.shape == (4, 4):
        return mi.ScalarTransform4f(value.tolist())
    if isinstance(value, tuple) and value and value[0] == "look_at":
        _, o, t, u = value
        return mi.ScalarTransform4f().look_at(origin=list(o), target=list(t), up=list(u))
    return value


def load_scene(mi, d: dict):
    return mi.load_dict(_to_mitsuba(mi, d))


# ---------------------------------------------------------------------- renders
def our_pipeline(path: Path, material: Path, size):
    """Our pipeline on the booth scene (floor, two groups), rendered once (cold)."""
    from app.core.pipeline import Pipeline

    pipe = Pipeline.from_file(path, size=size, material=str(material), illuminant="D65")
    bounds = tuple(tuple(map(float, np.ravel(b))) for b in pipe.scene.bounds)
    pipe.update(lights=booth_lights(bounds), group_illuminants={g: i for g, (i, _) in GROUPS.items()},
                group_scale={g: 1.0 for g in GROUPS}, floor=True, floor_albedo=FLOOR_ALBEDO,
                exposure=EXPOSURE, spp=1)
    pipe.render()
    return pipe


def ours_at(pipe, spp: int):
    """(frame, wall ms) of a new render at ``spp`` passes (mesh and BVH kept)."""
    pipe.update(spp=int(spp))
    pipe._cache.clear()
    t0 = time.perf_counter()
    frame = pipe.render()
    return frame, (time.perf_counter() - t0) * 1e3


def mitsuba_at(mi, scene, spp: int, seed: int = 0):
    """(XYZA image (H, W, 4) on our XYZ scale, wall ms)."""
    t0 = time.perf_counter()
    img = np.array(mi.render(scene, spp=int(spp), seed=int(seed)))
    ms = (time.perf_counter() - t0) * 1e3
    img[..., :3] *= 100.0 * np.pi * EXPOSURE
    return img, ms


def _white() -> np.ndarray:
    return colorimetry.illuminant_white_XYZ(spectral.illuminant("D65", spectral.WAVELENGTHS),
                                            spectral.WAVELENGTHS)


def delta(XYZ_a, XYZ_b, mask) -> np.ndarray:
    """Per-pixel ΔE00 over ``mask`` (reference white: D65 at Y = 100)."""
    return colorimetry.delta_E00_XYZ(np.asarray(XYZ_a, float)[mask], np.asarray(XYZ_b, float)[mask],
                                     _white())


def _stats(d: np.ndarray) -> dict:
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "pixels": int(d.size)}


def systematic(d1: float, n1: int, d2: float, n2: int) -> float:
    """The part of a mean ΔE00 against Mitsuba that its noise does not explain: the fit
    ΔE(n) = a + b/√n through references of n1 and n2 samples per pixel, returns a (as
    :func:`bench.accuracy.mitsuba_compare.compare` does)."""
    b = (d1 - d2) / (1 / np.sqrt(n1) - 1 / np.sqrt(n2))
    return float(d2 - b / np.sqrt(n2))


def pass_profile(pipe, passes: int = 8) -> dict:
    """Median ms of one pass split into ray casting (primary + shadow rays) and shading."""
    import cad
    from app.core import stages

    cam, s = pipe.camera(), pipe.settings
    tracer = pipe._tracer_for(pipe._last_mesh)
    ray_ms, shade_ms = [], []
    for p in range(1, passes + 1):
        t0 = time.perf_counter()
        gb = cad.raycast(tracer, cam.jittered(*cad.pixel_jitter(p)), pipe._pass_lights(p))
        t1 = time.perf_counter()
        stages.shade(gb, pipe._shading_materials(gb), s.interpolation)
        ray_ms.append((t1 - t0) * 1e3)
        shade_ms.append((time.perf_counter() - t1) * 1e3)
    return {"raycast_ms": float(np.median(ray_ms)), "shade_ms": float(np.median(shade_ms)),
            "raycast_stats_ms": {k: float(v) for k, v in gb.stats.items() if k.endswith("_ms")}}


def _first_below(curve: list, limit: float = 1.0):
    hit = next((c for c in curve if c["dE00_mean"] <= limit), None)
    return None if hit is None else {"spp": hit["spp"], "ms": hit["ms"]}


def compare_scene(mi, name: str, material: Path, tmp: Path, size, spp_ours: int, spp_ref: int,
                  ladder_ours, ladder_mi) -> dict:
    pipe = our_pipeline(SCENES[name], material, size)
    mesh = pipe._last_mesh
    floor_index = mesh.part_names.index("floor")
    ply = tmp / f"{name}.ply"
    write_ply(part_only(mesh, floor_index), ply)
    groups = {g: i for g, (i, _) in GROUPS.items()}
    scene = load_scene(mi, scene_dict(ply, floor_rect(mesh, floor_index), pipe.camera(),
                                      pipe.settings.lights.sources, groups, 1))
    mitsuba_at(mi, scene, 1)  # JIT warm-up
    seed0, ref_ms = mitsuba_at(mi, scene, spp_ref, seed=0)
    seed1, _ = mitsuba_at(mi, scene, spp_ref, seed=1)
    flip, overlap = orient(pipe.coverage(), seed0[..., 3])
    if flip:
        seed0, seed1 = seed0[:, ::-1], seed1[:, ::-1]
    ref = (seed0 + seed1) / 2.0  # the reference: 2 × spp_ref samples per pixel
    gb = pipe.gbuffer()
    mask = erode(gb.hit & (seed0[..., 3] > 0.999) & (seed1[..., 3] > 0.999))
    # noise of one spp_ref image (ΔE between two seeds / √2) and of the reference (/ 2)
    noise = delta(seed0[..., :3], seed1[..., :3], mask)
    ladder, frame = _ladder(mi, scene, pipe, ref, mask, flip, ladder_ours, ladder_mi)
    on_floor = gb.hit & (gb.part_id == floor_index)
    regions = {"all": mask, "part": mask & ~on_floor, "floor": mask & on_floor}
    d = {k: _stats(delta(frame.XYZ, ref[..., :3], m)) for k, m in regions.items()}
    sys_est = {k: systematic(delta(frame.XYZ, seed0[..., :3], m).mean(), spp_ref,
                             d[k]["mean"], 2 * spp_ref) for k, m in regions.items()}
    ratio_Y = {k: float(np.median(frame.XYZ[m][:, 1] / np.maximum(ref[..., 1][m], 1e-9)))
               for k, m in regions.items()}
    return {"triangles": int(mesh.n_triangles), "size": list(size), "spp_ours": spp_ours,
            "spp_mitsuba_ref": 2 * spp_ref, "mirrored": flip, "mask_overlap": overlap,
            "dE00": d, "mitsuba_noise_dE00": _stats(noise / 2.0),
            "mitsuba_noise_dE00_one_seed": _stats(noise / np.sqrt(2.0)),
            "dE00_mean_systematic": sys_est, "median_Y_ratio_ours_over_mitsuba": ratio_Y,
            "ours_ms": ladder["ours"][-1]["ms"], "mitsuba_ref_ms_per_seed": ref_ms, "ladder": ladder,
            "time_to_dE1": {"ours": _first_below(ladder["ours"]),
                            "mitsuba": _first_below(ladder["mitsuba"])},
            "ours_pass_profile": pass_profile(pipe), "ours_frame_timings_ms": frame.timings}


def _ladder(mi, scene, pipe, ref, mask, flip, ladder_ours, ladder_mi) -> tuple[dict, object]:
    """Mean/p95 ΔE00 against Mitsuba's reference versus warm wall time at each spp, and our
    frame at the last (largest) spp."""
    out, frame = {"ours": [], "mitsuba": []}, None
    for spp in ladder_ours:
        frame, ms = ours_at(pipe, spp)
        d = delta(frame.XYZ, ref[..., :3], mask)
        out["ours"].append({"spp": spp, "ms": ms, "dE00_mean": float(d.mean()),
                            "dE00_p95": float(np.percentile(d, 95))})
    for spp in ladder_mi:
        if spp <= 8:
            mitsuba_at(mi, scene, spp, seed=7)  # any kernel for this spp compiled outside the timing
        img, ms = mitsuba_at(mi, scene, spp, seed=2)
        img = img[:, ::-1] if flip else img
        d = delta(img[..., :3], ref[..., :3], mask)
        out["mitsuba"].append({"spp": spp, "ms": ms, "dE00_mean": float(d.mean()),
                               "dE00_p95": float(np.percentile(d, 95))})
    return out, frame


def chart(results: dict, path: Path) -> None:
    """Mean ΔE00 against Mitsuba's reference versus wall time, log-log, one panel per scene."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = results["scenes"]
    fig, axes = plt.subplots(1, len(scenes), figsize=(5.2 * len(scenes), 4.2), squeeze=False)
    for ax, (name, res) in zip(axes[0], scenes.items(), strict=True):
        for who, colour in (("ours", "tab:blue"), ("mitsuba", "tab:orange")):
            pts = res["ladder"][who]
            ax.loglog([p["ms"] for p in pts], [p["dE00_mean"] for p in pts], "o-", c=colour,
                      label=f"{who} mean")
            ax.loglog([p["ms"] for p in pts], [p["dE00_p95"] for p in pts], "x:", c=colour,
                      alpha=0.6, label=f"{who} p95")
            for p in pts:
                ax.annotate(str(p["spp"]), (p["ms"], p["dE00_mean"]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        ax.axhline(1.0, c="grey", lw=0.8, ls="--")
        ax.axhline(res["mitsuba_noise_dE00"]["mean"], c="tab:orange", lw=0.8, ls="-.",
                   label="Mitsuba reference noise")
        w, h = res["size"]
        ax.set(title=f"{name} booth, {w}×{h}, ΔE00 vs Mitsuba {res['spp_mitsuba_ref']} spp",
               xlabel="wall time (ms)", ylabel="ΔE00 (part + floor)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def compare(size=(320, 240), spp_ours: int = 256, spp_ref: int = 1024, max_mi: int = 1024,
            scenes=tuple(SCENES), ladder: bool = True) -> dict:
    """Both scenes (see the module docstring): ours up to ``spp_ours`` (powers of 2, the last
    is the converged render), Mitsuba's reference two seeds × ``spp_ref``, its ladder up to
    ``max_mi`` on a third seed. ``ladder=False``: ours at ``spp_ours`` only, no Mitsuba ladder
    (an accuracy-only run against a larger reference)."""
    import os

    mi = mitsuba()
    ladder_ours = [2 ** k for k in range(int(np.log2(spp_ours)) + 1)]
    ladder_mi = [2 ** k for k in range(int(np.log2(max_mi)) + 1)]
    if not ladder:
        ladder_ours, ladder_mi = [spp_ours], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        mat = tmp / "mitsuba-roughplastic.h5"
        measured_material(MitsubaSample(mi)).save(mat)
        tab_s = time.perf_counter() - t0
        out = {name: compare_scene(mi, name, mat, tmp, size, spp_ours, spp_ref, ladder_ours, ladder_mi)
               for name in scenes}
    return {"variant": mi.variant(), "mitsuba": mi.__version__, "cpus": os.cpu_count(),
            "load_average": os.getloadavg(), "tabulate_s": tab_s, "groups": GROUPS,
            "floor_albedo": FLOOR_ALBEDO, "scenes": out}


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="Ours versus Mitsuba 3 in a two-light booth "
                                             "(soap box and demo part, grey floor).")
    ap.add_argument("--quick", action="store_true",
                    help="160×120, ours 64 spp, Mitsuba 2 × 256 spp reference")
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--spp-ours", type=int, default=256, help="power of 2")
    ap.add_argument("--spp-ref", type=int, default=1024, help="per seed (two seeds)")
    ap.add_argument("--max-mitsuba", type=int, default=1024, help="top of Mitsuba's ladder")
    ap.add_argument("--scenes", nargs="+", choices=list(SCENES), default=list(SCENES))
    ap.add_argument("--accuracy-only", action="store_true",
                    help="ours at --spp-ours only, no ladders; writes booth_compare_accuracy.json")
    ap.add_argument("--no-write", action="store_true", help="print only (no JSON, no chart)")
    args = ap.parse_args(argv)
    if args.quick:
        res = compare((160, 120), 64, 256, 256, tuple(args.scenes))
    else:
        res = compare(tuple(args.size), args.spp_ours, args.spp_ref, args.max_mitsuba,
                      tuple(args.scenes), ladder=not args.accuracy_only)
    text = json.dumps(res, indent=1, default=float)
    print(text)
    if args.accuracy_only and not args.no_write:
        RESULTS.with_name("booth_compare_accuracy.json").write_text(text + "\n")
    elif not args.no_write:
        RESULTS.write_text(text + "\n")
        chart(res, CHART)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
