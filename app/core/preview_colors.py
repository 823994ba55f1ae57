"""Preview colours: what the raster preview paints each part while the camera moves.

The preview is drawn by VTK with a headlight, so it needs each part's colour as lit from
the front, not its shaded average. The brightest third of a part's pixels in the last full
render approximates that: they face the light, and they carry the material and illuminant
the user chose (a measured gold under tungsten light previews gold, not grey).
"""

from __future__ import annotations

import numpy as np

from spectral.core.colorimetry import decode_sRGB, encode_sRGB

#: the share of a part's pixels, brightest first, whose mean is its preview colour
BRIGHT_SHARE = 1.0 / 3.0
#: parts seen in fewer pixels keep their previous colour (too few to say)
MIN_PIXELS = 16
#: Rec. 709 luminance weights of linear sRGB
_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def part_preview_colors(srgb: np.ndarray, part_id: np.ndarray, part_names) -> dict:
    """Each seen part's preview colour from a rendered frame.

    Parameters
    ----------
    srgb : (H, W, 3) uint8, the displayed frame (sRGB-encoded).
    part_id : (H, W) int, index into ``part_names`` of the part each pixel shows, -1 on misses.
    part_names : sequence of str, the G-buffer's part names.

    Returns
    -------
    dict name -> (r, g, b) floats in [0, 1]: the mean, in linear light, of the brightest
    :data:`BRIGHT_SHARE` of the part's pixels, re-encoded as sRGB; parts with fewer than
    :data:`MIN_PIXELS` pixels are absent.
    """
    ids = np.asarray(part_id).ravel()
    rgb = np.asarray(srgb).reshape(-1, 3)
    seen = np.flatnonzero(ids >= 0)
    order = seen[np.argsort(ids[seen], kind="stable")]  # pixels grouped by part
    starts = np.searchsorted(ids[order], np.arange(len(part_names) + 1))
    out = {}
    for i, name in enumerate(part_names):
        mine = order[starts[i]:starts[i + 1]]
        if mine.size < MIN_PIXELS:
            continue
        linear = decode_sRGB(rgb[mine].astype(np.float64) / 255.0)
        luminance = linear @ _LUMINANCE
        keep = max(1, int(round(mine.size * BRIGHT_SHARE)))
        brightest = np.argpartition(luminance, mine.size - keep)[mine.size - keep:]
        mean = linear[brightest].mean(axis=0)
        out[str(name)] = tuple(float(v) for v in np.atleast_1d(encode_sRGB(mean)))
    return out
