"""Closed loop of issue 6 §7: measure the virtual red satin through the simulated rig,
render the demo scene with the measured table, and compare with the ground truth.

The ground truth (bench/accuracy/ground_truth.py) evaluates the virtual sample's spectral
BRDF per pixel at 1 nm with no bands and no tables. Every part of the demo scene wears
the satin here, as in the measurement. The measured files come from

    spectracad measure --simulate --sample red-satin --step 20 --bands all --seed 1 \
        --out out/rig/red_satin_20.h5
    spectracad measure --simulate --sample red-satin --step 10 --bands all --seed 1 \\
        --scene out/rig/demo_scene_angles.npz --margin 1 --out out/rig/red_satin_10_scene.h5

    spectracad measure --simulate --sample red-satin --step 20 --bands all --seed 1 \
        --symmetry orthotropic --out out/rig/sym/red_satin_20_ortho.h5

(bench/rig.py writes the scene angles; a full 10° anisotropic run is 41 076 poses, so the
10° table is scene-driven; the orthotropic 20° run measures one mirror image of each cell
plus 24 verification poses, python -m bench.rig --symmetric). Usage: python -m bench.closed_loop [FILES...]
Writes bench/results/closed_loop.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from app.core.pipeline import Pipeline
from app.demo import demo_part
from bench.accuracy import ground_truth as gt

REPO = Path(__file__).resolve().parents[1]

SIZE = (320, 240)
DEFAULT_FILES = {
    "bundled analytic 20°": "red-satin",
    "simulated rig 20° (full plan)": "out/rig/red_satin_20.h5",
    "simulated rig 20° (scene-driven)": "out/rig/red_satin_20_scene.h5",
    "simulated rig 20° (orthotropic)": "out/rig/sym/red_satin_20_ortho.h5",
    "simulated rig 10° (scene-driven)": "out/rig/red_satin_10_scene.h5",
}
RESULTS = REPO / "bench" / "results" / "closed_loop.json"


def main(argv: list[str]) -> int:
    files = {Path(a).name: a for a in argv} or DEFAULT_FILES
    pipe = Pipeline.from_file(demo_part(), size=SIZE, material="red-satin", illuminant="D65")
    satin = gt.virtual_sample("red-satin")
    materials = {name: satin for name in pipe.scene.part_names}
    box = gt.reference(pipe, materials=materials)
    centre = gt.reference(pipe, materials=materials, supersample=1)
    white = gt.white_XYZ(pipe)
    out = {"size": SIZE, "illuminant": "D65", "rows": {}}
    for label, path in files.items():
        if not (path == "red-satin" or Path(path).exists()):
            print(f"{label:34s} missing {path}: run the measure command in this script's docstring")
            continue
        pipe.set_material(str(path))
        frame = pipe.render()
        row = {"file": str(path),
               "box": gt.delta_E(frame.XYZ, box, white, hit=frame.hit),
               "pixel_centre": gt.delta_E(frame.XYZ, centre, white, hit=frame.hit)}
        out["rows"][label] = row
        print(f"{label:34s} ΔE00 vs box truth mean {row['box']['mean']:.2f} p95 {row['box']['p95']:.2f};"
              f" vs pixel-centre truth mean {row['pixel_centre']['mean']:.2f}"
              f" p95 {row['pixel_centre']['p95']:.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {RESULTS.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
