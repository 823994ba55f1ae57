"""Qt-free edits of the scene's lights: new lights placed around a part, rect geometry as
width, height and facing, and the rule for removing one.

Every function returns new plain data (:class:`app.core.settings.LightSpec`, tuples of
them); the Lights dock (:mod:`app.qt.qt_lights`) sets the result as one model value.

Angles follow a directional light's: (azimuth, elevation) in degrees of where the light
comes *from*, azimuth in the xy plane from +x, elevation above it. A rect's *facing* is
that of the light it emits along its normal ``u × v``: a panel above the part shining
straight down faces elevation 90, like a directional light from straight above.

New lights deliver an irradiance of about 1 (a unit directional light at normal
incidence, the renderer's photometric unit) at the part, so adding one never whites
out or blackens the view.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from app.core.booths import rect_irradiance_factor
from app.core.settings import LightSpec
from app.core.settings_fields import lights as parse_lights
from cad.lights import MM_PER_M

#: kinds the dock adds (an environment comes from its own box, with a map file)
ADDABLE_KINDS = ("directional", "point", "rect", "sphere")
#: a part's bounds when none is open (mm): a 100 mm cube on the ground
DEFAULT_BOUNDS = ((-50.0, -50.0, 0.0), (50.0, 50.0, 100.0))
#: placement of new lights, in units of the part's size (its bounding box's largest side)
RECT_HEIGHT, RECT_SIDE = 1.0, 1.5
SPHERE_RADIUS, SPHERE_OFFSET = 0.1, 1.5
POINT_OFFSET = 1.5
#: where a new directional light comes from (deg): a fill from the front left
FILL_AZIMUTH, FILL_ELEVATION = -135.0, 35.0
#: |elevation| (deg) above which a rect's normal counts as vertical (its azimuth is read from u)
VERTICAL_DEG = 89.999


def light_angles(vector) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of where a light travelling along ``vector`` comes from."""
    d = -np.asarray(vector, float) / np.linalg.norm(vector)
    return float(np.degrees(np.arctan2(d[1], d[0]))), float(np.degrees(np.arcsin(np.clip(d[2], -1, 1))))


def light_vector(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """The travel direction of a light coming from (azimuth, elevation)."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    return tuple(float(-x) for x in (np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)))


# ---------------------------------------------------------------------- rect geometry
def rect_edges(width: float, height: float, azimuth_deg: float, elevation_deg: float) -> tuple[tuple, tuple]:
    """Edge vectors (u, v) in mm of a ``width`` × ``height`` rect facing (azimuth, elevation).

    ``u`` is horizontal, ``(sin a, −cos a, 0) · width``; ``v = (n × û) · height`` with ``n``
    the emitted light's travel direction, so ``u × v`` points along ``n``. Facing straight
    down (elevation 90, azimuth 180) gives the booth diffuser's u along +y, v along +x.
    """
    a = math.radians(azimuth_deg)
    n = np.asarray(light_vector(azimuth_deg, elevation_deg))
    u_hat = np.array([math.sin(a), -math.cos(a), 0.0])
    v_hat = np.cross(n, u_hat)
    return tuple(map(float, u_hat * width)), tuple(map(float, v_hat * height))


def rect_shape(u, v) -> tuple[float, float, float, float]:
    """(width, height, azimuth, elevation) of a rect with edges ``u``, ``v``: the inverse of
    :func:`rect_edges` for a rect whose ``u`` is horizontal.

    The facing is that of ``u × v``; when it is vertical its azimuth is read from ``u``.
    """
    u, v = np.asarray(u, float), np.asarray(v, float)
    azimuth, elevation = light_angles(np.cross(u, v))
    if abs(elevation) > VERTICAL_DEG:
        azimuth = math.degrees(math.atan2(u[0], -u[1]))
    return float(np.linalg.norm(u)), float(np.linalg.norm(v)), azimuth, elevation


def with_rect_size(spec: LightSpec, width: float | None = None, height: float | None = None) -> LightSpec:
    """``spec`` with its edges scaled to ``width``/``height`` mm, their directions kept."""
    u, v = np.asarray(spec.u, float), np.asarray(spec.v, float)
    if width is not None:
        u = u / np.linalg.norm(u) * width
    if height is not None:
        v = v / np.linalg.norm(v) * height
    return replace(spec, u=tuple(map(float, u)), v=tuple(map(float, v)))


def with_rect_facing(spec: LightSpec, azimuth_deg: float, elevation_deg: float) -> LightSpec:
    """``spec`` turned to face (azimuth, elevation), its width and height kept."""
    width, height, _, _ = rect_shape(spec.u, spec.v)
    u, v = rect_edges(width, height, azimuth_deg, elevation_deg)
    return replace(spec, u=u, v=v)


# ---------------------------------------------------------------------- new lights
def part_frame(bounds) -> tuple[np.ndarray, float, float]:
    """(centre of the bounds, top z, size = the largest side) of a part's bounds (mm)."""
    lo, hi = (np.asarray(b, float).ravel() for b in (bounds if bounds is not None else DEFAULT_BOUNDS))
    return (lo + hi) / 2, float(hi[2]), float(max(hi - lo)) or 1.0


def new_light(kind: str, bounds, group: str = "key") -> LightSpec:
    """A new light of ``kind`` placed around a part with ``bounds`` (None: :data:`DEFAULT_BOUNDS`).

    A rect :data:`RECT_HEIGHT` part sizes above the top, facing down, side :data:`RECT_SIDE`
    sizes; a sphere of radius :data:`SPHERE_RADIUS` sizes :data:`SPHERE_OFFSET` sizes up
    from the top and to the side (+x); a point light as far up, on the other side (−x);
    a directional fill.
    Intensities give an irradiance of about 1 at the part's top centre.
    """
    if kind not in ADDABLE_KINDS:
        raise ValueError(f"new light: expected a kind of {', '.join(ADDABLE_KINDS)}, got {kind!r}")
    centre, top, size = part_frame(bounds)
    if kind == "directional":
        return LightSpec("directional", light_vector(FILL_AZIMUTH, FILL_ELEVATION), 1.0, group)
    if kind == "rect":
        side, height = RECT_SIDE * size, RECT_HEIGHT * size
        u, v = rect_edges(side, side, 180.0, 90.0)
        radiance = 1.0 / rect_irradiance_factor(side, side, height)
        position = (float(centre[0]), float(centre[1]), top + height)
        return LightSpec("rect", position, radiance, group, u=u, v=v)
    offset = (SPHERE_OFFSET if kind == "sphere" else POINT_OFFSET) * size
    side = offset if kind == "sphere" else -offset  # apart, when both are added
    position = (float(centre[0]) + side, float(centre[1]), top + offset)
    distance_m = math.hypot(offset, offset) / MM_PER_M  # to the top centre
    if kind == "point":
        return LightSpec("point", position, distance_m**2, group)
    radius_m = SPHERE_RADIUS * size / MM_PER_M  # E = L π r² / d² facing the sphere
    return LightSpec("sphere", position, distance_m**2 / (math.pi * radius_m**2), group,
                     radius=SPHERE_RADIUS * size)


def light_groups(sources) -> list[str]:
    """The groups of the lights a user may join (environments' groups excluded), in order."""
    return list(dict.fromkeys(s.group for s in sources if s.kind != "environment"))


def added(sources, kind: str, bounds) -> tuple:
    """``sources`` plus a new light of ``kind``, in the first existing group (or "key"), after
    the last light that is not an environment (environments stay behind the lights, so the
    Lights dock's boxes, which environments have none of, are numbered 1..n)."""
    groups = light_groups(sources)
    at = 1 + max((i for i, s in enumerate(sources) if s.kind != "environment"), default=-1)
    new = new_light(kind, bounds, groups[0] if groups else "key")
    return checked((*sources[:at], new, *sources[at:]))


# ---------------------------------------------------------------------- edits
def can_remove(sources) -> bool:
    """A light may go only while another remains: a render without lights is an error
    (an environment counts as a light, both ways)."""
    return len(sources) > 1


def removed(sources, index: int) -> tuple:
    """``sources`` without light ``index``; ValueError if it is the only light."""
    if not can_remove(sources):
        raise ValueError("the last light cannot be removed: add another light first")
    return tuple(s for i, s in enumerate(sources) if i != index)


def replaced(sources, index: int, spec: LightSpec) -> tuple:
    """``sources`` with light ``index`` replaced by ``spec``, checked by the schema."""
    return checked(tuple(spec if i == index else s for i, s in enumerate(sources)))


def checked(sources) -> tuple:
    """``sources`` parsed by the settings schema (ValueError naming the problem)."""
    return parse_lights(tuple(sources))
