"""Rig benchmark: simulated duration of the seed protocol, naive order vs the planner.

    python -m bench.rig            # timing table (+ pilot run, scene plan)
    python -m bench.rig --rss      # also peak RSS of runs with full image storage
    python -m bench.rig --symmetric   # also: orthotropic vs full measured material

Timing model: rig.timing.TimingModel defaults (printed), the same numbers the
simulators run on. The HDR profile (frames per band, mean exposure per band) comes from a
pilot simulated run of the virtual red satin on a coarse (45°) grid, and the cost model
is checked against the simulated clock of that pilot run.

The seed protocol: full 4-D grid at 20° (θ 0..80°, φ 0..340°), 16 bands, HDR.
Steps, cumulative: naive (every grid cell, grid order, filters 1..16 at each pose, a dark
frame after every frame) -> dark frames cached per exposure and white epoch -> ordering
(serpentine / greedy poses, alternating filter direction) -> reciprocity -> scene-driven
(cells the demo scene's G-buffer uses, margin 1 node). Mirror symmetries (rig.symmetry):
orthotropic (mirror u and v) and mirror u alone, with their verification poses, on the full
grid and with the scene. For isotropic samples the isotropic 3-D grid replaces the 4-D one.

``--symmetric`` measures the virtual red satin twice through the simulated rig (seed 1,
noise on; the runs are reused when their files exist):

    spectracad measure --simulate --sample red-satin --step 20 --bands all --seed 1 \
        --out out/rig/sym/red_satin_20_full.h5
    spectracad measure --simulate --sample red-satin --step 20 --bands all --seed 1 \
        --symmetry orthotropic --out out/rig/sym/red_satin_20_ortho.h5

and reports their simulated hours, the symmetry check of the orthotropic run, and demo
renders (320 x 240, D65, every part in the material) of each against the other and
against the 1 nm ground truth of the virtual sample (bench/closed_loop.py's reference).
Figures go to bench/results/rig.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rig.journal import Journal
from rig.ordering import CostModel, estimate_duration, naive_steps, order_plan
from rig.plan import HDRPolicy, build_plan, make_grid, scene_cell_mask
from rig.simulate import run_simulated
from rig.timing import TimingModel

ROOT = Path(__file__).resolve().parents[1]

SEED_HOURS = 13.0
PILOT_FRACTION = 0.04       # random cells of the 20° grid measured by the pilot run
PILOT_NOISE_FLOOR = HDRPolicy().noise_floor
TARGET_HOURS = SEED_HOURS / 4
BANDS = tuple(range(16))
RESULTS = ROOT / "bench" / "results" / "rig.json"


def pilot(timing: TimingModel, target_snr: float) -> dict:
    """Coarse simulated run: HDR profile per band and the cost model's accuracy."""
    hdr = dataclasses.replace(HDRPolicy(), target_snr=target_snr,
                              noise_floor=PILOT_NOISE_FLOOR if target_snr else 0.0)
    grid = make_grid(20.0)
    cells = np.random.default_rng(0).random(grid.shape) < PILOT_FRACTION
    plan = order_plan(build_plan(grid, BANDS, hdr=hdr, cell_mask=cells), timing)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = run_simulated(plan, d, sample="red-satin", seed=5)
        wall = time.perf_counter() - t0
        with Journal(d) as j:
            samples = [s for s in j.samples() if s.pose >= 0]
            steps = j.steps()
    frames = {b: np.mean([len(s.exposures) for s in samples if s.band == b]) for b in BANDS}
    expo = {b: np.mean([np.mean(plan.hdr.start_s * plan.hdr.factor ** np.array(s.exposures))
                        for s in samples if s.band == b]) for b in BANDS}
    sim_s = steps[-1][3] - steps[0][2]
    est = estimate_duration(plan, timing, frames_per_band=frames, exposure_s=expo).total_s
    return {"state": r.state, "poses": plan.n_poses, "frames": frames, "exposure": expo,
            "sim_s": sim_s, "estimate_s": est, "wall_s": wall}


def demo_scene_angles():
    """Local angles of the demo scene (320 x 240, its default light), or None."""
    try:
        from app.core.pipeline import Pipeline
        from app.demo import demo_part

        g = Pipeline.from_file(demo_part(), size=(320, 240), material="red-satin").gbuffer()
    except Exception as exc:                    # the bench reports what it could not do
        print(f"(scene-driven plan skipped: {exc!r})")
        return None
    hit = g.hit[None] & (g.visibility > 0)
    return g.theta_i, g.phi_i, g.theta_o[None], g.phi_o[None], hit


def table(timing: TimingModel, seed_hdr: dict, snr_hdr: dict, angles) -> list:
    seed = dict(frames_per_band=seed_hdr["frames"], exposure_s=seed_hdr["exposure"])
    hdr = dict(frames_per_band=snr_hdr["frames"], exposure_s=snr_hdr["exposure"])
    grid = make_grid(20.0)
    full = build_plan(grid, BANDS, reciprocal=False)
    rows = [("naive: all cells, grid order, dark per frame, HDR to 25% FS", full.n_poses,
             estimate_duration(full, timing, naive_steps(full), dark_per_frame=True, **seed)),
            ("+ HDR stops at ROI SNR 300 or noise < 5e-4 of white", full.n_poses,
             estimate_duration(full, timing, naive_steps(full), dark_per_frame=True, **hdr)),
            ("+ darks cached per exposure and white epoch", full.n_poses,
             estimate_duration(full, timing, naive_steps(full), **hdr))]
    ordered = order_plan(full, timing)
    rows.append((f"+ ordering ({ordered.order})", full.n_poses,
                 estimate_duration(ordered, timing, **hdr)))
    recip = order_plan(build_plan(grid, BANDS, reciprocal=True), timing)
    rows.append(("+ reciprocity", recip.n_poses, estimate_duration(recip, timing, **hdr)))
    for sym in ("mirror_u", "orthotropic"):
        plan = order_plan(build_plan(grid, BANDS, symmetry=sym), timing)
        rows.append((f"+ {sym} symmetry (incl. {len(plan.checks)} verification poses)",
                     plan.n_poses, estimate_duration(plan, timing, **hdr)))
    if angles is not None:
        for margin, sym in ((1, "none"), (0, "none"), (1, "orthotropic")):
            mask = scene_cell_mask(grid, *angles, margin=margin)
            scene = order_plan(build_plan(grid, BANDS, cell_mask=mask, symmetry=sym), timing)
            name = (f"{'+ ' if sym == 'none' else 'orthotropic + '}scene-driven (demo scene, "
                    f"margin {margin}: {mask.mean():.0%} of cells)")
            rows.append((name,
                         scene.n_poses, estimate_duration(scene, timing, **hdr)))
    iso = order_plan(build_plan(make_grid(20.0, isotropic=True), BANDS), timing)
    rows.append(("isotropic sample instead: 3-D grid + reciprocity", iso.n_poses,
                 estimate_duration(iso, timing, **hdr)))
    return rows


_RSS_CHILD = """
import json, resource, sys, tempfile
from rig.ordering import order_plan
from rig.plan import build_plan, make_grid
from rig.simulate import run_simulated
step = float(sys.argv[1])
plan = order_plan(build_plan(make_grid(step, isotropic=True), (0, 7, 12)))
with tempfile.TemporaryDirectory() as d:
    r = run_simulated(plan, d, sample="red-satin", seed=1, store_images=True,
                      sensor_shape=(1024, 1344))
    import pathlib
    size = sum(p.stat().st_size for p in pathlib.Path(d).rglob("*.npy"))
print(json.dumps({"state": r.state, "poses": plan.n_poses, "stored_mb": size / 2**20,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def rss() -> list[dict]:
    """Peak RSS of full-frame (1024 x 1344) runs of two plan sizes, in fresh processes."""
    out = []
    for step in (45.0, 30.0):
        res = subprocess.run([sys.executable, "-c", _RSS_CHILD, str(step)], cwd=ROOT,
                             capture_output=True, text=True, check=True)
        out.append(json.loads(res.stdout.strip().splitlines()[-1]))
    return out


def compare(path: str, against: str = "red-satin") -> dict:
    """Measured material vs the bundled one and vs the virtual sample's exact band signal
    ``H (f cos θi)`` at the same nodes: relative differences per cell and band."""
    import spectral
    from rig.kinematics import angles_to_vectors
    from rig.sim.samples import sample_from_spec

    measured = spectral.MeasuredBRDF.load(path)
    bundled = spectral.load_material(against)
    ti, pi_, to, po = np.meshgrid(*measured.grid.axes.values(), indexing="ij")
    wi, wo = angles_to_vectors(ti, pi_), angles_to_vectors(to, po)
    wl = np.asarray(measured.band_wavelengths)
    f = np.asarray(sample_from_spec(against).brdf(wi, wo, wl), float)
    exact = (f * np.cos(ti)[..., None]) @ np.asarray(measured.H).T
    out = {}
    for name, ref in (("exact", exact), ("bundled", bundled.table())):
        if ref.shape != measured.signals.shape:
            out[name] = f"shapes differ: {ref.shape} vs {measured.signals.shape}"
            continue
        scale = np.maximum(np.abs(ref), 0.01 * np.abs(ref).max(axis=tuple(range(ref.ndim - 1))))
        rel = np.abs(measured.table() - ref) / scale
        out[name] = {"median": float(np.median(rel)), "p95": float(np.percentile(rel, 95)),
                     "max": float(rel.max()), "filled_cells":
                     measured.provenance.get("cells_filled_nearest")}
    return out


def render_differences(materials, reference: str = "red-satin-5deg") -> dict:
    """Mean and 95th-percentile ΔE00 of demo-scene renders (320 x 240, D65) in each material
    against the same render in ``reference`` (a stand-in for the spectral ground truth)."""
    import spectral
    from app.core.pipeline import Pipeline
    from app.demo import demo_part
    from spectral.core.colorimetry import delta_E00_XYZ, illuminant_white_XYZ

    p = Pipeline.from_file(demo_part(), size=(320, 240), material=reference)
    ref, hit = p.render().XYZ, p.gbuffer().hit
    white = illuminant_white_XYZ(spectral.illuminant("D65", p.wavelengths), p.wavelengths)
    out = {}
    for mat in materials:
        p.set_material(mat)
        d = delta_E00_XYZ(p.render().XYZ, ref, white)[hit]
        out[mat] = {"mean_dE00": float(d.mean()), "p95_dE00": float(np.percentile(d, 95))}
    return out


SYM_DIR = ROOT / "out" / "rig" / "sym"
SYM_RUNS = {"full": [], "orthotropic": ["--symmetry", "orthotropic"]}


def symmetric_runs() -> dict:
    """Material files of the full and the orthotropic measurement (run when missing)."""
    files = {}
    for name, extra in SYM_RUNS.items():
        out = SYM_DIR / f"red_satin_20_{name[:5]}.h5"
        if not out.exists():
            cmd = [sys.executable, "-m", "app.cli", "measure", "--simulate", "--sample",
                   "red-satin", "--step", "20", "--bands", "all", "--seed", "1",
                   "--out", str(out), *extra]
            print("running:", " ".join(cmd[2:]), flush=True)
            subprocess.run(cmd, cwd=ROOT, check=True, stderr=subprocess.DEVNULL)
        files[name] = out
    return files


def symmetric_comparison(files: dict) -> dict:
    """Simulated hours and poses of each run, the symmetry check, and demo-render ΔE00 of
    the orthotropic material against the full one and of both against the ground truth."""
    import spectral
    from app.core.pipeline import Pipeline
    from app.demo import demo_part
    from bench.accuracy import ground_truth as gt
    from spectral.core.colorimetry import delta_E00_XYZ

    pipe = Pipeline.from_file(demo_part(), size=(320, 240), material="red-satin",
                              illuminant="D65")
    satin = gt.virtual_sample("red-satin")
    truth = gt.reference(pipe, materials={n: satin for n in pipe.scene.part_names})
    white = gt.white_XYZ(pipe)
    out, frames = {}, {}
    for name, path in files.items():
        prov = spectral.MeasuredBRDF.load(path).provenance
        pipe.set_material(str(path))
        frames[name] = pipe.render()
        out[name] = {"file": str(path.relative_to(ROOT)),
                     "simulated_h": (prov["time_end"] - prov["time_start"]) / 3600,
                     "poses": json.loads(prov["plan"])["n_poses"],
                     "vs_truth": gt.delta_E(frames[name].XYZ, truth, white, hit=frames[name].hit),
                     "cells_mirrored": prov.get("cells_mirrored"),
                     "symmetry_check": prov.get("symmetry_check")}
    hit = frames["full"].hit & frames["orthotropic"].hit
    d = delta_E00_XYZ(frames["orthotropic"].XYZ, frames["full"].XYZ, white)[hit]
    out["orthotropic_vs_full"] = {"mean_dE00": float(d.mean()),
                                  "p95_dE00": float(np.percentile(d, 95)),
                                  "max_dE00": float(d.max()), "pixels": int(hit.sum())}
    return out


def print_symmetric(res: dict) -> None:
    for name in SYM_RUNS:
        r = res[name]
        print(f"{name:12s} {r['poses']:5d} poses, simulated {r['simulated_h']:.2f} h; demo render vs"
              f" 1 nm truth ΔE00 mean {r['vs_truth']['mean']:.3f} p95 {r['vs_truth']['p95']:.3f}")
    c = res["orthotropic"]["symmetry_check"]
    print(f"symmetry check: {c['n_checks']} verification poses x 16 bands, rms difference "
          f"{c['z_rms']:.2f}x the noise (max {c['z_max_abs']:.1f}x; per element "
          f"{ {k: round(v, 2) for k, v in c['per_element'].items()} }), relative median "
          f"{c['relative']['median']:.3%} p95 {c['relative']['p95']:.2%}: "
          f"{'ABOVE THE NOISE' if c['above_noise'] else 'within the noise'}")
    d = res["orthotropic_vs_full"]
    print(f"demo render, orthotropic vs full material: ΔE00 mean {d['mean_dE00']:.3f} "
          f"p95 {d['p95_dE00']:.3f} max {d['max_dE00']:.3f} ({d['pixels']} pixels)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rss", action="store_true", help="measure peak RSS with image storage")
    ap.add_argument("--compare", metavar="H5", help="only compare a measured red satin with "
                                                    "the bundled and the exact one")
    ap.add_argument("--symmetric", action="store_true",
                    help="also measure (or reuse) the full and the orthotropic red satin and "
                         "compare them")
    ap.add_argument("--render", nargs="+", metavar="MATERIAL",
                    help="only: ΔE00 of demo renders in these materials vs red-satin-5deg")
    args = ap.parse_args()
    if args.render:
        print(json.dumps(render_differences(args.render), indent=1))
        return 0
    if args.compare:
        print(json.dumps(compare(args.compare), indent=1))
        return 0
    timing = TimingModel()
    print("timing model:", json.dumps(dataclasses.asdict(timing)))
    print("cost model:", CostModel.from_timing(timing))
    profiles = {}
    for snr in (0.0, 300.0):
        prof = profiles[snr] = pilot(timing, snr)
        print(f"pilot (red satin, {PILOT_FRACTION:.0%} of the 20° cells: {prof['poses']} poses x 16"
              f" bands; {'seed HDR' if not snr else 'SNR/noise-floor HDR'}):"
              f" simulated {prof['sim_s'] / 3600:.3f} h, estimate {prof['estimate_s'] / 3600:.3f} h"
              f" (ratio {prof['sim_s'] / prof['estimate_s']:.3f}), wall {prof['wall_s']:.1f} s")
        print("  frames/band", [round(v, 2) for v in prof["frames"].values()])
        print("  mean exposure/band (s)", [round(v, 3) for v in prof["exposure"].values()])
    rows = table(timing, profiles[0.0], profiles[300.0], demo_scene_angles())
    base = rows[0][2].total_s
    print(f"\n{'seed protocol, 20° grid, 16 bands, HDR':66s} {'poses':>6s} {'hours':>7s} {'x':>6s}")
    for name, poses, d in rows:
        print(f"{name:66s} {poses:6d} {d.total_s / 3600:7.2f} {base / d.total_s:6.2f}")
        print(f"{'':66s}        {d}")
    best = min(d.total_s for _, _, d in rows[:-1]) / 3600
    ortho = next(d for name, _, d in rows if name.startswith("+ orthotropic")).total_s / 3600
    print(f"\nbest anisotropic plan: {best:.2f} h; full 20° grid of an orthotropic sample "
          f"(every cell filled, checked): {ortho:.2f} h (target {TARGET_HOURS:.2f} h: "
          f"{'met' if ortho < TARGET_HOURS else 'NOT met'})")
    results = {"timing_model": dataclasses.asdict(timing), "rows": [
        {"plan": name, "poses": poses, "hours": d.total_s / 3600, "moves_h": d.move_s / 3600,
         "filters_h": d.filter_s / 3600, "exposures_h": d.exposure_s / 3600,
         "darks_h": d.dark_s / 3600} for name, poses, d in rows],
        "pilot_ratio_sim_over_estimate": {str(k): v["sim_s"] / v["estimate_s"]
                                          for k, v in profiles.items()}}
    if args.symmetric:
        results["symmetric"] = symmetric_comparison(symmetric_runs())
        print()
        print_symmetric(results["symmetric"])
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    if args.rss:
        for r in rss():
            print(f"full images, {r['poses']} poses x 3 bands, 1024x1344: stored "
                  f"{r['stored_mb']:.0f} MB, peak RSS {r['peak_rss_mb']:.0f} MB ({r['state']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
