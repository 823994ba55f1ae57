"""Spectral-core benchmark (issue 3 §11), every figure measured in one run.

At 1024×768 on the soap-box part in red satin with one shadowed directional light:

* relight time (illuminant change: ``spectral.relight`` of the band buffer) divided by
  the time of a plain copy of the same band buffer — target ≤ 2; also the product path
  (compiled hit-pixel relight + sRGB kernels) and a whole relight ``Pipeline.render()``
  (illuminant change to a frame ready to show), each over the same copy;
* frame time with the measured BRDF divided by the frame time with an analytic Phong
  material through the same pipeline (ray cast + shade + relight + display, BVH kept)
  — target ≤ 1.3;
* Wiener accuracy on the headline split (bench/wiener_accuracy.py has the full table);
* peak resident memory of a whole 1024×768 ``spectracad render`` in a fresh process
  — target ≤ 1 GB.

Usage: python -m bench.spectral [--repeat 5] [--part FILE]
Writes bench/results/spectral.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import spectral
from app.core import stages
from app.core.pipeline import Pipeline
from spectral.render import pixel_kernels

REPO = Path(__file__).resolve().parents[1]

RESULTS = REPO / "bench" / "results" / "spectral.json"
SIZE = (1024, 768)
TARGETS = {"relight_over_copy": 2.0, "measured_over_phong": 1.3, "peak_rss_mb": 1024}


def default_part() -> Path:
    candidates = (REPO.parent / "shared/data/cad/occt/ec_soapbox-A.stp",
                  REPO / "tests/data/cad/ec_soapbox-A.stp")
    for p in candidates:
        if p.exists():
            return p
    raise FileNotFoundError("soap box part not found")


def best_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return min(times)


def relight_ratio(pipe: Pipeline, repeat: int) -> dict:
    bands = pipe.band_images()
    mats = [pipe.relight_matrices(), None]
    pipe.set_illuminant("A")
    mats[1] = pipe.relight_matrices()
    state = {"i": 0}

    def relight():
        state["i"] ^= 1
        spectral.relight(bands, mats[state["i"]])

    gb = pipe.gbuffer()
    index = pixel_kernels.hit_index(gb.hit)

    def kernels():  # the product path: hit pixels only (compact rows), then the sRGB frame
        state["i"] ^= 1
        XYZ = pixel_kernels.relight_hits(bands, mats[state["i"]], gb.hit, index)
        pixel_kernels.XYZ_hits_to_sRGB8(XYZ, gb.hit, "sRGB", index)

    def render():  # what the user waits for: an illuminant change to a frame ready to show
        state["i"] ^= 1
        pipe.set_illuminant(("D65", "A")[state["i"]])
        pipe.render()

    copy_ms = best_ms(lambda: {g: b.copy() for g, b in bands.items()}, repeat)
    relight_ms = best_ms(relight, repeat)
    kernel_ms = best_ms(kernels, repeat)
    render_ms = best_ms(render, repeat)
    return {"relight_ms": relight_ms, "copy_ms": copy_ms, "relight_over_copy": relight_ms / copy_ms,
            "relight_kernels_ms": kernel_ms, "relight_render_ms": render_ms,
            "relight_render_over_copy": render_ms / copy_ms,
            "relight_render_counters": dict(pipe.counters)}


def frame_ms(pipe: Pipeline, repeat: int) -> float:
    """A new view's frame: ray cast, shade, relight, display (mesh and BVH cached)."""
    def frame():
        for stage in ("raycast", "shade", "relight", "display"):
            pipe._cache.pop(stage, None)
        pipe.render()

    return best_ms(frame, repeat)


def phong_like(material) -> object:
    """An analytic Phong material with the satin's diffuse colour, in the same bands."""
    H = material.H
    red = spectral.analytic.red_fabric_reflectance(spectral.WAVELENGTHS)
    phong = spectral.PhongMaterial.from_spectra(H, red, 0.04, 30.0)
    phong.H, phong.name = H, "phong"
    return phong


def frame_ratio(part: Path, repeat: int) -> dict:
    pipe = Pipeline.from_file(part, size=SIZE, material="red-satin")
    pipe.render()
    measured = frame_ms(pipe, repeat)
    stages.register_material("bench-phong", phong_like(stages.material("red-satin")))
    pipe.set_material("bench-phong")
    pipe.render()
    phong = frame_ms(pipe, repeat)
    return {"frame_measured_ms": measured, "frame_phong_ms": phong,
            "measured_over_phong": measured / phong}


def wiener_headline() -> dict:
    from bench import wiener_accuracy as wa

    bands = spectral.BandModel.default()
    rng = np.random.default_rng(0)
    out = {}
    for label, noise in (("camera noise, 1 frame", bands.noise), ("2 LSB", wa.LSBNoise(2))):
        r = wa.evaluate(bands, wa.HEADLINE[0], wa.HEADLINE[1], noise, rng, 3)
        out[label] = {"mean_dE00": r["mean_dE00"], "max_dE00": r["max_dE00"],
                      "prior": wa.HEADLINE[0], "test": wa.HEADLINE[1]}
    return out


def peak_rss_mb(part: Path) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "app.cli", "render", str(part), "--material", "red-satin",
               "--width", str(SIZE[0]), "--height", str(SIZE[1]), "--out", f"{tmp}/x.png",
               "--json", f"{tmp}/x.json"]
        subprocess.run(cmd, check=True, cwd=REPO, capture_output=True, env={**os.environ})
        report = json.loads(Path(f"{tmp}/x.json").read_text())
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"peak_rss_mb": report["peak_rss_mb"], "children_max_rss_mb": child}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--part", type=Path, default=None)
    args = ap.parse_args(argv)
    part = args.part or default_part()
    pipe = Pipeline.from_file(part, size=SIZE, material="red-satin")
    pipe.render()
    results = {"part": part.name, "size": SIZE, "cpus": os.cpu_count(),
               "load_average": os.getloadavg(), "targets": TARGETS}
    results.update(relight_ratio(pipe, args.repeat))
    results.update(frame_ratio(part, args.repeat))
    results["wiener"] = wiener_headline()
    results.update(peak_rss_mb(part))
    for k in ("relight_ms", "copy_ms", "relight_over_copy", "relight_kernels_ms", "relight_render_ms",
              "relight_render_over_copy", "frame_measured_ms", "frame_phong_ms",
              "measured_over_phong", "peak_rss_mb"):
        print(f"{k:22s} {results[k]:9.2f}")
    for label, r in results["wiener"].items():
        print(f"wiener ({label}): mean {r['mean_dE00']:.3f}, max {r['max_dE00']:.3f} ΔE00")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1, default=float) + "\n")
    print(f"wrote {RESULTS.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
