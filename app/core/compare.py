"""Compare mode (issue 13): two sides of one view and the CIEDE2000 map between them.

A *side* is the current settings with a few overrides (:data:`SIDE_FIELDS`): its own
materials, illuminant and display. The camera, image size, lights and quality are the
view's, so both sides see the same pixels and the map compares like with like.

The ΔE00 is the one the quality chooser and the benches use
(:func:`spectral.core.colorimetry.delta_E00`, colour-science's ``delta_E(..., "CIE 2000")``)
on CIELAB relative to a reference white (:func:`app.core.quality.settings_white_XYZ`, the
perfect white under the side's illuminant at its exposure). Two colour bases:

* ``"scene"``: the rendered XYZ (``Frame.XYZ``), what the material reflects; the default
  when both sides share the display.
* ``"shown"``: the soft proof the monitor shows (``Frame.srgb`` decoded, sRGB white): the
  only basis in which two display methods or profiles differ; the default when they do.

Qt-free; the GUI (:mod:`app.qt.qt_compare`) binds to :class:`CompareModel` and runs
:func:`compare_job` in the render worker.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from psygnal import evented

from app.core.quality import settings_white_XYZ
from app.core.settings import RenderSettings, SettingsError
from spectral.core import colorimetry

#: the settings a side may override (flat names of :class:`RenderSettings`)
SIDE_FIELDS = ("material", "material_map", "illuminant", "display", "display_method")
BASES = ("scene", "shown")
#: reference white of side B's Lab: side A's (one observer looks at both) or its own
WHITES = ("A", "each")
SIDES = ("A", "B")


def side_settings(base: RenderSettings, overrides: dict) -> RenderSettings:
    """``base`` with one side's ``overrides`` applied (``base.with_``).

    Parameters
    ----------
    base : the view's settings (camera, size, lights, quality shared by both sides).
    overrides : flat names of :data:`SIDE_FIELDS` -> value. ``material`` gives every part
        that material (the view's per-part map is dropped) unless ``material_map`` is also
        given; ``material_map`` (part -> material) is merged over the resulting map;
        ``illuminant`` lights every light group (the view's per-group illuminants are
        dropped); ``display``/``display_method`` are the profile and conversion method.

    Raises
    ------
    SettingsError : an override outside :data:`SIDE_FIELDS`, or a value the schema rejects.
    """
    unknown = sorted(set(overrides) - set(SIDE_FIELDS))
    if unknown:
        raise SettingsError(f"compare side: {', '.join(unknown)} cannot differ between the sides "
                            f"(only {', '.join(SIDE_FIELDS)})")
    changes = {k: v for k, v in overrides.items() if k != "material_map"}
    material_map = {} if "material" in overrides else dict(base.material_map)
    material_map.update(overrides.get("material_map", {}))
    changes["material_map"] = material_map
    if "illuminant" in overrides:
        changes["group_illuminants"] = {}
    return base.with_(**changes)


@dataclass(frozen=True)
class Sides:
    """The overrides of side A and side B (dicts of :data:`SIDE_FIELDS`), as an immutable value."""

    a: dict = field(default_factory=dict)
    b: dict = field(default_factory=dict)

    def settings(self, base: RenderSettings) -> tuple[RenderSettings, RenderSettings]:
        """(settings of A, settings of B) over the view's ``base``."""
        return side_settings(base, self.a), side_settings(base, self.b)

    def swapped(self) -> Sides:
        return Sides(dict(self.b), dict(self.a))

    def b_equals_a(self) -> Sides:
        return Sides(dict(self.a), dict(self.a))

    def with_b(self, **changes) -> Sides:
        """Side B with ``changes`` (a value of None removes that override)."""
        b = {**self.b, **changes}
        return Sides(dict(self.a), {k: v for k, v in b.items() if v is not None})

    def with_b_part_material(self, part: str, material: str) -> Sides:
        """Side B with ``material`` on ``part`` only (added to its per-part overrides)."""
        return self.with_b(material_map={**self.b.get("material_map", {}), part: material})


def copied_side(settings: RenderSettings) -> dict:
    """Overrides that make a side equal to ``settings`` (side B when compare mode is entered).

    ``side_settings(settings, copied_side(settings)) == settings``; later edits of the view
    then change side A only. The illuminant is copied only when no light group has its own
    (an illuminant override clears the per-group ones)."""
    out = {"material": settings.material, "material_map": dict(settings.material_map),
           "display": settings.display.profile, "display_method": settings.display.method}
    if not settings.group_illuminants:
        out["illuminant"] = str(settings.illuminant)
    return out


def basis_of(settings_a: RenderSettings, settings_b: RenderSettings) -> str:
    """"shown" when the sides' displays differ (scene XYZ would not see it), else "scene"."""
    return "shown" if settings_a.display != settings_b.display else "scene"


def shown_XYZ(srgb8: np.ndarray) -> np.ndarray:
    """XYZ (0–100, sRGB white Y = 100) of 8-bit sRGB pixels, (..., 3) uint8 -> (..., 3) float."""
    linear = colorimetry.decode_sRGB(np.asarray(srgb8, float) / 255.0)
    return 100.0 * np.linalg.solve(colorimetry.XYZ_to_RGB_matrix("sRGB"), linear.reshape(-1, 3).T).T.reshape(
        linear.shape)


def side_XYZ_and_white(frame, settings: RenderSettings, basis: str,
                       where: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The side's XYZ in ``basis`` and its own reference white (3,).

    ``where``: (H, W) bool, the pixels wanted ((n, 3) XYZ of them, in row-major order);
    None: the whole (H, W, 3) image.
    """
    if basis == "scene":
        XYZ = np.asarray(frame.XYZ, float)
        return (XYZ if where is None else XYZ[where]), settings_white_XYZ(settings)
    if basis == "shown":
        srgb = frame.srgb if where is None else frame.srgb[where]
        return shown_XYZ(srgb), shown_XYZ(np.full(3, 255, np.uint8))
    raise ValueError(f"colour basis {basis!r}: expected one of {', '.join(BASES)}")


def _Lab_image(XYZ: np.ndarray, white: np.ndarray, where: np.ndarray) -> np.ndarray:
    """(H, W, 3) CIELAB of the (n, 3) ``XYZ`` of the ``where`` pixels, NaN elsewhere (the
    background is not converted: on a 640×480 view of the demo that is 6× the part's pixels)."""
    out = np.full(where.shape + (3,), np.nan)
    out[where] = colorimetry.XYZ_to_Lab(XYZ, white)
    return out


def delta_E_map(Lab_a: np.ndarray, Lab_b: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """CIEDE2000 between two Lab images where ``mask`` holds, NaN elsewhere.

    Parameters
    ----------
    Lab_a, Lab_b : (H, W, 3) CIELAB (L in 0–100).
    mask : (H, W) bool, the pixels to compare (the part's pixels on both sides).

    Returns
    -------
    (H, W) float32 ΔE00 (unitless; 1 ≈ a just-noticeable difference), NaN outside ``mask``.
    """
    out = np.full(mask.shape, np.nan, np.float32)
    out[mask] = colorimetry.delta_E00(Lab_a[mask], Lab_b[mask])
    return out


def statistics(delta_E: np.ndarray, mask: np.ndarray) -> dict:
    """Mean, 95th percentile (linear interpolation), max and count of ``delta_E`` over ``mask``.

    Parameters
    ----------
    delta_E : (H, W) ΔE00 map; mask : (H, W) bool.

    Returns
    -------
    dict with ``mean``, ``p95``, ``max`` (floats; None when no pixel) and ``pixels`` (int).
    """
    values = np.asarray(delta_E, float)[mask]
    if values.size == 0:
        return {"mean": None, "p95": None, "max": None, "pixels": 0}
    return {"mean": float(values.mean()), "p95": float(np.percentile(values, 95)),
            "max": float(values.max()), "pixels": int(values.size)}


@dataclass(frozen=True, eq=False)
class Comparison:
    """Two rendered sides and their ΔE00 map (:func:`compare_frames`).

    Attributes
    ----------
    settings_a, settings_b : RenderSettings of the sides; frame_a, frame_b : their Frames.
    basis : "scene" or "shown"; white : "A" or "each" (side B's Lab white).
    white_a, white_b : (3,) XYZ reference whites of each side's Lab.
    Lab_a, Lab_b : (H, W, 3) CIELAB images, NaN where neither side shows the part;
    mask : (H, W) bool, part pixels on both sides.
    delta_E : (H, W) float32 ΔE00, NaN outside ``mask``; stats : :func:`statistics` of it.
    """

    settings_a: RenderSettings
    settings_b: RenderSettings
    frame_a: object
    frame_b: object
    basis: str
    white: str
    white_a: np.ndarray
    white_b: np.ndarray
    Lab_a: np.ndarray
    Lab_b: np.ndarray
    mask: np.ndarray
    delta_E: np.ndarray
    stats: dict

    def Lab(self, side: str) -> np.ndarray:
        if side not in SIDES:
            raise ValueError(f"side {side!r}: expected A or B")
        return self.Lab_a if side == "A" else self.Lab_b

    def hit(self, side: str) -> np.ndarray:
        return (self.frame_a if side == "A" else self.frame_b).hit


def compare_frames(frame_a, frame_b, settings_a: RenderSettings, settings_b: RenderSettings, *,
                   basis: str | None = None, white: str = "A") -> Comparison:
    """The ΔE00 map and statistics between two frames of the same camera and size.

    ``basis``: "scene" or "shown" (default :func:`basis_of`); ``white``: "A" (both sides'
    Lab relative to side A's white: the difference one adapted observer sees) or "each"
    (each side relative to its own illuminant's white: what chromatic adaptation leaves).
    """
    if frame_a.hit.shape != frame_b.hit.shape:
        raise ValueError(f"the sides are {frame_a.size[0]}×{frame_a.size[1]} and "
                         f"{frame_b.size[0]}×{frame_b.size[1]} pixels: they must share the view")
    if white not in WHITES:
        raise ValueError(f"white {white!r}: expected one of {', '.join(WHITES)}")
    basis = basis or basis_of(settings_a, settings_b)
    where = frame_a.hit | frame_b.hit  # a probe may pick a part pixel of either side
    XYZ_a, white_a = side_XYZ_and_white(frame_a, settings_a, basis, where)
    XYZ_b, white_b = side_XYZ_and_white(frame_b, settings_b, basis, where)
    white_b = white_a if white == "A" else white_b
    Lab_a, Lab_b = _Lab_image(XYZ_a, white_a, where), _Lab_image(XYZ_b, white_b, where)
    mask = frame_a.hit & frame_b.hit
    de = delta_E_map(Lab_a, Lab_b, mask)
    return Comparison(settings_a, settings_b, frame_a, frame_b, basis, white, white_a, white_b,
                      Lab_a, Lab_b, mask, de, statistics(de, mask))


def render_sides(pipe, settings_a: RenderSettings, settings_b: RenderSettings, **options) -> Comparison:
    """Render both sides with pipelines derived from ``pipe`` and compare them.

    The derived pipelines share ``pipe``'s scene, meshes, BVH and stage outputs
    (:meth:`app.core.pipeline.Pipeline.derive`): a side equal to the view costs nothing,
    an illuminant override one relight, a material override one shading. ``pipe`` is not
    changed. ``options``: :func:`compare_frames`'s ``basis`` and ``white``.
    """
    frames = []
    for s in (settings_a, settings_b):
        side = pipe.derive()
        side.update(s)
        frames.append(side.render())
    return compare_frames(frames[0], frames[1], settings_a, settings_b, **options)


def compare_job(pipe, base: RenderSettings, sides: Sides, white: str = "A") -> Comparison:
    """Worker job: :func:`render_sides` of ``sides`` over the view's settings ``base``.

    Raises
    ------
    RuntimeError : the worker has no pipeline of ``base``'s part (nothing rendered yet).
    """
    if pipe is None or str(pipe.settings.part) != str(base.part):
        raise RuntimeError("compare: the view has no rendered part yet; open a part first")
    return render_sides(pipe, *sides.settings(base), white=white)


def pixel_delta_E(cmp: Comparison, first: tuple, second: tuple) -> float:
    """ΔE00 between two picked pixels, each ``(side, x, y)`` (side "A" or "B", pixels from the
    top left), in the comparison's Lab (its basis and whites); NaN where a pixel shows the part
    on neither side (its Lab is not computed)."""
    labs = [_pixel_Lab(cmp, *pick) for pick in (first, second)]
    return float(colorimetry.delta_E00(labs[0], labs[1]))


def _pixel_Lab(cmp: Comparison, side: str, x: int, y: int) -> np.ndarray:
    h, w = cmp.mask.shape
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"pixel ({x}, {y}) is outside the {w}×{h} image")
    return cmp.Lab(side)[y, x]


def pixel_probe(cmp: Comparison, first: tuple, second: tuple) -> dict:
    """The ΔE00 of two picks (``(side, x, y)`` each) with what each pixel is: a JSON-ready dict
    ``{"first": {side, x, y, hit, Lab}, "second": {...}, "delta_E": float or None}``; Lab and
    ΔE are None on background (a miss has no colour to compare)."""
    picks = []
    for side, x, y in (first, second):
        lab = _pixel_Lab(cmp, side, int(x), int(y))
        hit = bool(cmp.hit(side)[y, x])
        picks.append({"side": side, "x": int(x), "y": int(y), "hit": hit,
                      "Lab": [float(v) for v in lab] if hit else None})
    both = picks[0]["hit"] and picks[1]["hit"]
    return {"first": picks[0], "second": picks[1],
            "delta_E": pixel_delta_E(cmp, first, second) if both else None}


#: what the viewport shows in compare mode: A left of the split and B right of it, A and B
#: side by side (each whole, at half size), one side, or the false-colour ΔE00 map
SHOW = ("split", "side", "A", "B", "dE")
#: pixel probes: the same pixel on both sides, or two pixels (two clicks; each of the side
#: under the click, else the first of A and the second of B)
PROBE_MODES = ("same", "pair")


@evented
@dataclass
class CompareModel:
    """Compare mode's state, set on the GUI thread (:mod:`app.qt.qt_compare` binds to it).

    ``active``: compare mode on; side A is the view, ``b`` side B's overrides
    (:data:`SIDE_FIELDS`, :func:`copied_side` when entered); ``white``: :data:`WHITES`;
    ``show``/``split``: :data:`SHOW` and the split's position (0–1 of the width);
    ``probe_mode``: :data:`PROBE_MODES`; ``stats``: the shown comparison's
    :func:`statistics` (None before one); ``probe``: the last :func:`pixel_probe`;
    ``busy`` while a comparison renders.
    """

    active: bool = False
    b: dict = field(default_factory=dict)
    white: str = "A"
    show: str = "split"
    split: float = 0.5
    probe_mode: str = "same"
    stats: dict | None = None
    probe: dict | None = None
    busy: bool = False
