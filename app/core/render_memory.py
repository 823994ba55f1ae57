"""Memory a render needs, estimated before any allocation, and the refusal above a limit.

A render holds per pixel the G-buffer (hit, ids, positions, normals, frames; angles per
light), the band images per light group and the display images; a spectral export adds the
(H, W, M) spectral radiance and its temporaries. Peak bytes per pixel were measured with
``tracemalloc`` (peak of ``Pipeline.render`` at 162×120 and 322×240, the difference over
the pixel difference; screw.step, iso view, spp 1; ``bench/render_memory.py``):

=====================================  ================
case                                   peak bytes/pixel
=====================================  ================
1 light                                195
3 lights (3 groups)                    367
1 light + spectral image, 5 nm (81)    652
1 light + spectral image, 1 nm (401)   2483
3 lights + spectral image, 5 nm        956
=====================================  ================

so ``109 + 86 L`` for the render and ``M (5.0 + 0.8 G)`` more for a spectral image
(L lights, G light groups, M wavelength samples). Per-triangle memory (mesh, BVH) does not
scale with the pixels and is left out: the estimate is a floor, which is why the default
limit keeps a fifth of the available memory free.
"""

from __future__ import annotations

import math

#: bytes per pixel of a render: fixed part and per light (measured, see the module docstring)
BYTES_PER_PIXEL = 109.0
BYTES_PER_PIXEL_PER_LIGHT = 86.0
#: bytes per pixel and wavelength sample of a spectral image: fixed and per light group
BYTES_PER_SAMPLE = 5.0
BYTES_PER_SAMPLE_PER_GROUP = 0.8
#: share of the available memory a render may take by default
DEFAULT_SHARE = 0.8


class RenderTooLarge(ValueError):
    """The render would need more memory than the limit; one line with both sizes."""


def estimate_bytes(width: int, height: int, *, n_lights: int = 1, n_groups: int = 1,
                   n_wavelengths: int = 0) -> int:
    """Peak bytes of a render of ``width`` × ``height`` pixels.

    Parameters
    ----------
    width, height : int
        Image size (pixels).
    n_lights, n_groups : int
        Lights (G-buffer angles per light) and light groups (band images per group).
    n_wavelengths : int
        Samples of the spectral image when one is computed (export), else 0.

    Returns
    -------
    int
        Estimated peak (bytes), a floor: mesh and BVH memory not included.
    """
    per_pixel = BYTES_PER_PIXEL + BYTES_PER_PIXEL_PER_LIGHT * max(1, n_lights)
    per_pixel += n_wavelengths * (BYTES_PER_SAMPLE + BYTES_PER_SAMPLE_PER_GROUP * max(1, n_groups))
    return math.ceil(width * height * per_pixel)


def default_limit_bytes() -> int:
    """:data:`DEFAULT_SHARE` of the memory available now (MemAvailable)."""
    from cad.guard import available_memory_bytes

    return int(DEFAULT_SHARE * available_memory_bytes())


def check_render_memory(settings, *, limit_bytes: int | None = None, n_wavelengths: int = 0,
                        option: str = "--max-memory-gb") -> int:
    """Refuse a render whose estimate exceeds the limit; return the estimate (bytes).

    ``settings`` is a :class:`app.core.settings.RenderSettings`; ``n_wavelengths`` the
    spectral image's samples when one will be computed.
    """
    limit = default_limit_bytes() if limit_bytes is None else limit_bytes
    sources = tuple(settings.lights.sources)
    groups = {g for s in sources for g in s.groups}
    need = estimate_bytes(settings.width, settings.height, n_lights=len(sources),
                          n_groups=len(groups), n_wavelengths=n_wavelengths)
    if need > limit:
        origin = "" if limit_bytes is not None else (
            f" ({DEFAULT_SHARE:.0%} of the memory available now)")
        raise RenderTooLarge(
            f"render {settings.width}×{settings.height}: needs about {need / 2**30:.1f} GB "
            f"({need / (settings.width * settings.height):.0f} bytes/pixel, {len(sources)} "
            f"light(s)), more than the limit of {limit / 2**30:.1f} GB{origin}; render smaller "
            f"or raise the limit with {option}")
    return need
