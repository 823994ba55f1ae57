"""Peak memory per pixel of a render (the constants of ``app.core.render_memory``).

Renders a part at 162×120 and 322×240 (after a warm-up render of the same settings, so
mesh and BVH exist already), records the ``tracemalloc`` peak of ``Pipeline.render`` (and
of ``spectral_image`` with ``--spectral``) and prints the difference over the pixel
difference: the bytes each pixel costs, without what does not grow with the image.

Usage: python -m bench.render_memory [PART] [--lights N] [--step NM] [--spectral]
"""

from __future__ import annotations

import argparse
import gc
import tracemalloc

from app.core.pipeline import Pipeline
from app.core.render_memory import estimate_bytes
from app.core.settings import LightSpec, RenderSettings

SIZES = ((162, 120), (322, 240))


def peak_bytes(settings: RenderSettings, spectral: bool) -> int:
    """Traced peak (bytes) of one render (+ spectral image) once the geometry is ready."""
    w = settings.width
    pipe = Pipeline.from_settings(settings.with_(width=w - 2))
    pipe.render()
    pipe.update(settings)  # a new size: ray casting and everything after it again
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    pipe.render()
    if spectral:
        pipe.spectral_image()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak


def bytes_per_pixel(part: str, n_lights: int = 1, step: float = 5.0, spectral: bool = False) -> float:
    lights = tuple(LightSpec(vector=(-0.4 + 0.1 * k, 0.5, -0.77), group=f"g{k}")
                   for k in range(n_lights))
    peaks = [peak_bytes(RenderSettings().with_(part=part, width=w, height=h, lights=lights,
                                               wavelength_step=step), spectral)
             for w, h in SIZES]
    (w1, h1), (w2, h2) = SIZES
    return (peaks[1] - peaks[0]) / (w2 * h2 - w1 * h1)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("part", nargs="?", default="tests/data/cad/screw.step")
    p.add_argument("--lights", type=int, default=1)
    p.add_argument("--step", type=float, default=5.0)
    p.add_argument("--spectral", action="store_true")
    a = p.parse_args(argv)
    measured = bytes_per_pixel(a.part, a.lights, a.step, a.spectral)
    n_wl = round(400 / a.step) + 1 if a.spectral else 0
    model = estimate_bytes(1000, 1000, n_lights=a.lights, n_groups=a.lights,
                           n_wavelengths=n_wl) / 1e6
    print(f"{a.lights} light(s), {a.step:g} nm, spectral {a.spectral}: measured "
          f"{measured:.0f} bytes/pixel, model {model:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
