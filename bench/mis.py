"""MIS against light samples alone: mean ΔE00 against a converged render versus wall time.

    python -m bench.mis [--size 200 150] [--passes 256] [--reference 1024]

Three scenes of the demo part (its per-part materials: matte grip, glossy button and lens,
metal ring), each rendered progressively with ``quality.sampling`` = "light" and "mis";
after 1, 2, 4, … passes the frame's mean ΔE00 against the reference, over the pixels that
show the part or the floor and over the glossy parts alone (button, lens, ring: where the
BRDF's lobe is narrow), and the time so far, are recorded:

* booth: the textile booth's D65 tube (a 3 × part-size diffuser above the part), floor;
* environment: the bundled studio environment (resources/environments/studio.exr), floor;
* close panel: a rectangle 20 × the part's size, 0.3 part sizes above it (a light that
  fills most of the hemisphere), floor.

The reference of each scene is its MIS render at ``--reference`` passes (both methods
converge to the same image: tests/app/test_mis.py), drawn with other sample sequences
(:func:`independent_samples`: other seeds, the pixel jitter 10⁶ points further on), so
its noise is independent of the runs it judges. Both methods run in one process, one
after the other, on the same machine. Writes bench/results/mis.json and docs/bench/mis.png.
"""

from __future__ import annotations

import argparse
import json
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from app.core import booths
from app.core.pipeline import Pipeline
from app.core.quality import mean_de, white_XYZ
from app.core.settings import LightSpec

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "resources" / "demo" / "demo_part.step"
STUDIO = ROOT / "resources" / "environments" / "studio.exr"
MATERIALS = {"grip": "matte-paint", "button": "glossy-plastic", "lens_ring": "metal",
             "lens": "glossy-plastic"}
RESULTS = ROOT / "bench" / "results" / "mis.json"
CHART = ROOT / "docs" / "bench" / "mis.png"
METHODS = ("light", "mis")


@contextmanager
def independent_samples():
    """Other seeds for every sample sequence of a render, restored afterwards."""
    import cad
    import cad.emitters
    import cad.environment
    from app.core import mis

    saved = (cad.pixel_jitter, cad.emitters.SAMPLE_SEED, cad.environment.ENV_SAMPLE_SEED,
             mis.PASS_SEED, mis.PIXEL_SEED)
    jitter = saved[0]
    cad.pixel_jitter = lambda p: jitter(p + 10**6) if p else (0.0, 0.0)
    cad.emitters.SAMPLE_SEED, cad.environment.ENV_SAMPLE_SEED = 31337, 27182
    mis.PASS_SEED, mis.PIXEL_SEED = 14142, 17320
    try:
        yield
    finally:
        (cad.pixel_jitter, cad.emitters.SAMPLE_SEED, cad.environment.ENV_SAMPLE_SEED,
         mis.PASS_SEED, mis.PIXEL_SEED) = saved


def _close_panel(settings, bounds):
    lo, hi = (np.asarray(b, float).ravel() for b in bounds)
    size = float(max(hi - lo))
    centre = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 0.3 * size)
    side = 20 * size
    return settings.with_(lights=(LightSpec("rect", centre, 1.0, "panel", u=(0.0, side, 0.0),
                                            v=(side, 0.0, 0.0)),), floor=True, exposure=0.6)


def scene(name: str, size, spp: int, sampling: str) -> Pipeline:
    p = Pipeline.from_file(DEMO, size=tuple(size), spp=spp, material_map=MATERIALS, sampling=sampling)
    if name == "booth":
        p.update(booths.apply_booth(p.settings, "textile", p.scene.bounds))
    elif name == "environment":
        p.update(lights=(LightSpec(kind="environment", file=str(STUDIO), group="env"),), floor=True)
    else:
        p.update(_close_panel(p.settings, p.scene.bounds))
    return p


GLOSSY = ("button", "lens", "lens_ring")


def glossy_mask(pipe):
    """(H, W) bool: the pixels of the glossy parts (the first pass's part ids)."""
    gb = pipe.gbuffer()
    ids = [gb.part_names.index(n) for n in GLOSSY if n in gb.part_names]
    return gb.hit & np.isin(gb.part_id, ids)


def convergence(name: str, size, passes: int, sampling: str, ref, white) -> list[dict]:
    """(passes, seconds so far, mean ΔE00 over the image and over the glossy parts) after
    1, 2, 4, … passes of one method."""
    p = scene(name, size, passes, sampling)
    p.gbuffer()  # tessellation and the first ray cast are the same for both methods
    glossy = glossy_mask(p)
    rows, k, elapsed = [], 1, 0.0
    while k <= passes:
        t0 = time.perf_counter()
        frame = p.render(passes=k)
        elapsed += time.perf_counter() - t0
        de = {mask_name: round(mean_de(frame.XYZ, frame.hit & mask, ref.XYZ, ref.hit, white), 4)
              for mask_name, mask in (("mean_dE00", frame.hit), ("glossy_dE00", glossy))}
        rows.append({"passes": k, "s": round(elapsed, 3), **de})
        k *= 2
    return rows


def time_to(rows: list[dict], target: float, key: str = "mean_dE00") -> float | None:
    return next((r["s"] for r in rows if r[key] <= target), None)


def chart(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.6), squeeze=False)
    for ax, (name, data) in zip(axes[0], results.items(), strict=True):
        for method, colour in zip(METHODS, ("tab:orange", "tab:blue"), strict=True):
            rows = data[method]
            label = "light samples" if method == "light" else "MIS (light + BRDF)"
            ax.loglog([r["s"] for r in rows], [r["mean_dE00"] for r in rows], "o-", c=colour,
                      label=f"{label}: image")
            ax.loglog([r["s"] for r in rows], [r["glossy_dE00"] for r in rows], "s--", c=colour,
                      ms=3, alpha=0.7, label=f"{label}: glossy parts")
            for r in rows[::2]:
                ax.annotate(str(r["passes"]), (r["s"], r["mean_dE00"]), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))
        ax.axhline(1.0, c="grey", lw=0.8, ls=":")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("mean ΔE00 vs converged")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, nargs=2, default=(200, 150))
    ap.add_argument("--passes", type=int, default=256)
    ap.add_argument("--reference", type=int, default=1024)
    ap.add_argument("--scenes", nargs="+", default=["booth", "environment", "close panel"])
    args = ap.parse_args(argv)
    results = {}
    for name in args.scenes:
        with independent_samples():
            ref_pipe = scene(name, args.size, args.reference, "mis")
            ref, white = ref_pipe.render(), white_XYZ(ref_pipe)
        results[name] = {m: convergence(name, args.size, args.passes, m, ref, white) for m in METHODS}
        for m in METHODS:
            last = results[name][m][-1]
            print(f"{name:12s} {m:5s}: ΔE00 {last['mean_dE00']:.3f} (glossy parts {last['glossy_dE00']:.3f}) "
                  f"after {last['passes']} passes, {last['s']:.1f} s; to ΔE00 <= 1: "
                  f"{time_to(results[name][m], 1.0)} s", flush=True)
    out = {"size": list(args.size), "reference_passes": args.reference, "scenes": results}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1))
    chart(results, CHART)
    print(f"wrote {RESULTS.relative_to(ROOT)} and {CHART.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
