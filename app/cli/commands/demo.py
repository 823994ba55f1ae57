"""``spectracad demo``: render the bundled demo scene headless (what ``make demo`` runs).

Renders the demo part in red satin under D65 (out/demo.png) and relights the same
band images under illuminant A (out/demo_A.png) without ray casting again.
"""

from __future__ import annotations

import time
from pathlib import Path

from app.cli import values as V
from app.demo import DEMO


def register(sub) -> None:
    p = sub.add_parser("demo", help="render the bundled demo scene", description=__doc__)
    p.add_argument("--out-dir", default="out", help="where to write (default: %(default)s)")
    p.add_argument("--width", type=V.pixels, default=1024)
    p.add_argument("--height", type=V.pixels, default=768)
    p.add_argument("--material", default="red-satin")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.core.pipeline import Pipeline
    from spectral import images

    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from app.core.render_memory import check_render_memory
    from app.core.settings import RenderSettings

    check_render_memory(RenderSettings().with_(width=args.width, height=args.height))
    t0 = time.perf_counter()
    pipe = Pipeline.from_file(DEMO.part, size=(args.width, args.height), material=args.material)
    for part, material in DEMO.materials_for(pipe.scene.part_names).items():
        pipe.set_material(material, part)
    load_ms = (time.perf_counter() - t0) * 1e3
    for name, illum in (("demo.png", "D65"), ("demo_A.png", "A")):
        pipe.set_illuminant(illum)
        frame = pipe.render()
        images.write_png(out / name, frame.srgb)
        stages = {"load": load_ms, **frame.timings} if name == "demo.png" else frame.timings
        text = ", ".join(f"{k} {v:.1f} ms" for k, v in stages.items() if "." not in k)
        print(f"wrote {out / name} ({args.width}×{args.height}, {args.material}, {illum}, "
              f"{frame.stats['triangles']} triangles): {text}")
    return 0
