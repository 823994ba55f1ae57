"""Benchmark scenes shared by the accuracy benchmarks."""

from __future__ import annotations


def demo_pipeline(size, material: str = "red-satin", illuminant: str = "D65"):
    """The demo view (``spectracad demo``'s part and per-part materials) at ``size``."""
    from app.core.pipeline import Pipeline
    from app.demo import DEMO_MATERIALS, demo_part

    pipe = Pipeline.from_file(demo_part(), size=size, material=material, illuminant=illuminant)
    for part, mat in DEMO_MATERIALS.items():
        if part in pipe.scene.part_names:
            pipe.set_material(mat, part)
    return pipe
