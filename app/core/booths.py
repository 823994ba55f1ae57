"""Viewing-booth presets: light groups, their spectra and illuminance at the sample, a floor.

A booth is an overhead diffuser (a rectangular area light facing down) above the part,
one light group per tube type, each with a spectrum from the illuminant registry and an
illuminance at the sample stated in lux. :func:`apply_booth` turns a preset into plain
settings (sources, group illuminants, group on/off, floor, exposure), so a saved view
holds the groups themselves and switching a tube on or off is a relight.

Photometric scale: an irradiance of 1 in the renderer's units (a unit directional light
at normal incidence) is :data:`REFERENCE_LUX` lux, and a white diffuser under it renders
at Y = 100 · exposure. A preset sets the exposure so that its nominal illuminance shows
a white at Y = 100 (as a camera's exposure would); the lux at the sample is then
``Y / (100 · exposure) · REFERENCE_LUX`` (checked by a test on a white plate).

The stated lux is the diffuser's direct light at the sample. The floor's bounce
(``scene.bounce``) cannot reach an upward-facing sample standing on the floor (its bounce
lights lie below the sample's horizon: the lux is unchanged, exactly); booth walls
(``scene.walls``) bounce about 7 % more onto it (measured on the white plate), which the
preset does not subtract. Presets leave walls and bounce off: the bounce costs 40–80 % more time per pass
and a G-buffer layer set per group (K = 4: over the booth's 1.5 GB memory target at
1024×768), and walls show their unlit backs to a camera outside the cabin; turn them on
per view (``--walls --bounce``).

Presets:

* ``iso3664-p1``: ISO 3664:2009 viewing condition P1 (critical comparison), D50 at 2000 lx.
* ``iso3664-p2``: ISO 3664:2009 P2 (practical appraisal), D50 at 500 lx.
* ``textile``: a multi-source textile/automotive booth with switchable D65, TL84 (CIE F11),
  A and CWF (CIE F2) groups. Illuminances are typical values of such booths (D65 1200 lx,
  TL84 1000 lx, A 800 lx, CWF 1000 lx), not a standard; only one group is on by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.core.settings import LightSpec, RenderSettings, SettingsError

#: lux of a unit irradiance (renderer units)
REFERENCE_LUX = 2000.0
#: the diffuser's height above the part's top and its side, in units of the part's size
DIFFUSER_HEIGHT, DIFFUSER_SIDE = 2.0, 3.0
FLOOR_ALBEDO = 0.5


@dataclass(frozen=True)
class Booth:
    """A preset: group -> (illuminant, lux at the sample); which groups are on at first."""

    name: str
    description: str
    groups: dict
    on: tuple


BOOTHS = {
    "iso3664-p1": Booth("iso3664-p1", "ISO 3664 P1: D50, 2000 lx", {"D50": ("D50", 2000.0)}, ("D50",)),
    "iso3664-p2": Booth("iso3664-p2", "ISO 3664 P2: D50, 500 lx", {"D50": ("D50", 500.0)}, ("D50",)),
    "textile": Booth("textile", "textile booth: D65, TL84 (F11), A, CWF (F2)",
                     {"D65": ("D65", 1200.0), "TL84": ("FL11", 1000.0), "A": ("A", 800.0),
                      "CWF": ("FL2", 1000.0)}, ("D65",)),
}


def booth_names() -> list[str]:
    return list(BOOTHS)


def rect_irradiance_factor(a: float, b: float, h: float) -> float:
    """Irradiance per unit radiance at a point a distance ``h`` below the centre of a
    parallel a × b Lambertian rectangle: the sum of the four corner form factors × π.

    E / L = 4 · ½ [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))], X = a/2h, Y = b/2h
    (point-to-parallel-rectangle form factor at a corner; Howell, *A Catalog of Radiation
    Heat Transfer Configuration Factors*, C-14).
    """
    x, y = a / (2 * h), b / (2 * h)
    sx, sy = math.sqrt(1 + x * x), math.sqrt(1 + y * y)
    return 2.0 * (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy))


def diffuser(bounds) -> tuple[tuple, tuple, tuple, float]:
    """(centre, u, v, height) of the overhead diffuser for a part's bounds (mm)."""
    lo, hi = (np.asarray(b, float).ravel() for b in bounds)
    size = float(max(hi - lo)) or 1.0
    side = DIFFUSER_SIDE * size
    height = DIFFUSER_HEIGHT * size
    centre = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + height)
    # u × v points down (-z): the diffuser emits towards the part
    return tuple(map(float, centre)), (0.0, side, 0.0), (side, 0.0, 0.0), height


def apply_booth(settings: RenderSettings, name: str, bounds) -> RenderSettings:
    """``settings`` lit by booth ``name`` around a part with ``bounds`` (see the module docstring)."""
    booth = BOOTHS.get(name)
    if booth is None:
        raise SettingsError(f"unknown booth {name!r}; known: {', '.join(BOOTHS)}")
    centre, u, v, height = diffuser(bounds)
    side = float(np.linalg.norm(u))
    per_radiance = rect_irradiance_factor(side, side, height)  # at the part's top centre
    sources = tuple(LightSpec("rect", centre, lux / REFERENCE_LUX / per_radiance, group, u=u, v=v)
                    for group, (_, lux) in booth.groups.items())
    brightest = max(lux for _, lux in booth.groups.values())
    return settings.with_(
        lights=sources, group_scale={g: 1.0 if g in booth.on else 0.0 for g in booth.groups},
        group_illuminants={g: ill for g, (ill, _) in booth.groups.items()},
        illuminant=booth.groups[booth.on[0]][0], floor=True, floor_albedo=FLOOR_ALBEDO,
        exposure=REFERENCE_LUX / brightest)


def switch_groups(settings: RenderSettings, switches: dict, groups=None) -> RenderSettings:
    """Group factors from ``{"TL84": "on", "D65": "off", "A": "0.5"}``: a relight only.

    ``groups``: the groups that may be switched (default: the ``LightSpec.groups`` of the
    settings' lights; a spectral environment's are known from its file only:
    ``Pipeline.light_groups()``).
    """
    scale = dict(settings.lights.group_scale)
    groups = set(groups) if groups is not None else {g for spec in settings.lights for g in spec.groups}
    for group, state in switches.items():
        if group not in groups:
            raise SettingsError(f"no light group {group!r}; groups: {', '.join(sorted(groups))}")
        scale[group] = {"on": 1.0, "off": 0.0}.get(state) if state in ("on", "off") else _factor(group, state)
    return settings.with_(group_scale=scale)


def _factor(group: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SettingsError(f"--group {group}={text}: expected on, off or a factor >= 0") from None
    if not math.isfinite(value) or value < 0:
        raise SettingsError(f"--group {group}={text}: expected on, off or a factor >= 0")
    return value
