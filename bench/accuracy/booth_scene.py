"""The booth comparison's scene as data, the same in ours and Mitsuba 3 (issue 12).

Used by :mod:`bench.accuracy.booth_compare` (which says how the two are compared):

* the part (the soap box, or the demo part) as our tessellation, exported as PLY with its
  vertex normals, in Mitsuba's ``roughplastic`` (GGX, α = 0.2, blue diffuse); ours renders
  that BSDF tabulated through the default band model
  (:func:`bench.accuracy.mitsuba_compare.measured_material`);
* the booth's floor (:func:`cad.with_floor`, a square under the part): ours a Lambertian grey
  of albedo :data:`FLOOR_ALBEDO` through the band model, Mitsuba a ``rectangle`` with a
  ``diffuse`` BSDF of the same reflectance;
* the camera of our iso view (vertical field of view, ``fov_axis: "y"``), a box filter;
* a lighting (the protocol of :class:`BoothLighting`: ``ours(bounds)`` gives our pipeline's
  changes, ``emitters(mi, lights)`` Mitsuba's emitters, ``describe()`` the results' record,
  ``checks(mi, material, tmp)`` any checks of the set-up, recorded with the results):
  ``"booth"``, the booth's overhead diffuser (:func:`app.core.booths.diffuser`) split into two
  halves along x, the ``D65`` group (−x half) and the ``A`` group (+x half), one-sided
  Lambertian emitters facing down, Mitsuba ``area`` emitters on ``rectangle`` shapes; or
  ``"environment"``, a grey lat-long sky with a window
  (:class:`bench.accuracy.booth_environment.EnvironmentLighting`).

Radiance scale: our area light of radiance L (relative units) in group g lights a white
diffuser at Y = 100 · exposure · E, E = ∫ L cos θe cos θi / r² dA (a solid-angle integral,
so mm or m alike), each group's spectrum S_g normalised to its own luminance
(:func:`spectral.relight_matrix`). Mitsuba's emitter g therefore gets the spectral radiance
L · S_g(λ) · s_g / (100 π), s_g = 100 π ∫ȳ / ∫ȳ S_g (:func:`mitsuba_compare.mitsuba_scale`),
and its XYZ film (which divides by ∫ȳ) is multiplied by 100 π · exposure.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

import spectral
from bench.accuracy.mitsuba_compare import SOAP_BOX, bsdf_dict, mitsuba_scale, spectrum_dict

ROOT = Path(__file__).resolve().parents[2]
SCENES = {"soapbox": SOAP_BOX, "demo": ROOT / "resources" / "demo" / "demo_part.step"}
#: group -> (illuminant, irradiance its half of the diffuser would give at the part's top
#: centre if it were the whole diffuser; each half gives about half of that)
GROUPS = {"D65": ("D65", 1.0), "A": ("A", 0.7)}
FLOOR_ALBEDO = 0.5


def booth_lights(bounds) -> tuple:
    """The booth's diffuser split into two halves (−x: D65, +x: A) as rect :class:`LightSpec`."""
    from app.core.booths import diffuser, rect_irradiance_factor
    from app.core.settings import LightSpec

    centre, u, v, height = diffuser(bounds)
    side = float(np.linalg.norm(u))
    per_radiance = rect_irradiance_factor(side, side, height)
    half = np.asarray(v) / 2.0
    out = []
    for sign, (group, (_, irradiance)) in zip((-1.0, 1.0), GROUPS.items(), strict=True):
        c = np.asarray(centre) + sign * half / 2.0
        out.append(LightSpec("rect", tuple(map(float, c)), irradiance / per_radiance, group,
                             u=tuple(map(float, u)), v=tuple(map(float, half))))
    return tuple(out)


def rect_to_world(center, u, v) -> np.ndarray:
    """4×4 matrix taking Mitsuba's ``rectangle`` ([−1, 1]², normal +z) onto center + s u + t v
    (s, t in [−½, ½]) with its normal along u × v."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    n = np.cross(u, v)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = u / 2, v / 2, n / np.linalg.norm(n), center
    return M


def emitter_spectrum(illuminant: str, radiance: float) -> np.ndarray:
    """Mitsuba's spectral radiance on :data:`spectral.WAVELENGTHS` for our area light of
    ``radiance`` in a group lit by ``illuminant`` (see the module docstring)."""
    S = spectral.illuminant(illuminant, spectral.WAVELENGTHS)
    return radiance * S * mitsuba_scale(illuminant) / (100.0 * np.pi)


def floor_rect(mesh, floor_index: int) -> tuple[np.ndarray, float]:
    """(centre (3,), edge mm) of the floor part's square in ``mesh``."""
    tri = mesh.triangles[mesh.part_ids == floor_index]
    pts = mesh.vertices[np.unique(tri)]
    lo, hi = pts.min(0), pts.max(0)
    return (lo + hi) / 2.0, float(hi[0] - lo[0])


def part_only(mesh, floor_index: int):
    """The mesh's triangles without the floor (all vertices kept), for :func:`write_ply`."""
    tri = mesh.triangles[mesh.part_ids != floor_index]
    return SimpleNamespace(vertices=mesh.vertices, normals=mesh.normals, triangles=tri,
                           n_triangles=len(tri))


def rect_emitters(lights, illuminants: dict) -> dict:
    """Mitsuba ``area`` emitters on ``rectangle`` shapes of rect LightSpecs (``illuminants``:
    group -> illuminant name), keyed ``light_<group>``."""
    return {f"light_{spec.group}": {
        "type": "rectangle", "to_world": rect_to_world(spec.vector, spec.u, spec.v),
        "emitter": {"type": "area", "radiance": spectrum_dict(
            emitter_spectrum(illuminants[spec.group], spec.intensity))}} for spec in lights}


class BoothLighting:
    """The booth's diffuser as two area lights, D65 and A (the lighting protocol of the
    module docstring; the other lighting is
    :class:`bench.accuracy.booth_environment.EnvironmentLighting`)."""

    name = "booth"

    def ours(self, bounds) -> dict:
        return {"lights": booth_lights(bounds), "group_illuminants": {g: i for g, (i, _) in GROUPS.items()},
                "group_scale": {g: 1.0 for g in GROUPS}}

    def emitters(self, mi, lights) -> dict:
        return rect_emitters(lights, {g: i for g, (i, _) in GROUPS.items()})

    def describe(self) -> dict:
        return {"lighting": self.name, "groups": GROUPS}

    def checks(self, mi, material: Path, tmp: Path) -> dict:
        return {}


def scene_dict(ply: Path, floor, camera, emitters: dict, spp: int) -> dict:
    """Mitsuba's scene as plain data (``to_world`` as 4×4 arrays or a ``("look_at", …)`` tuple;
    :func:`load_scene` converts them): part, floor, the ``emitters`` (name -> plugin dict:
    :func:`rect_emitters` or an ``envmap``), camera.

    ``floor``: (centre, edge) from :func:`floor_rect`.
    """
    centre, side = floor
    F = np.diag([side / 2, side / 2, 1.0, 1.0])
    F[:3, 3] = centre
    d = {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1,
                       "hide_emitters": True},
        "sensor": {"type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
                   "to_world": ("look_at", tuple(map(float, camera.eye)),
                                tuple(map(float, camera.target)), tuple(map(float, camera.up))),
                   "film": {"type": "hdrfilm", "width": camera.width, "height": camera.height,
                            "pixel_format": "xyza", "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "part": {"type": "ply", "filename": str(ply), "bsdf": bsdf_dict()},
        "floor": {"type": "rectangle", "to_world": F,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "spectrum",
                                                              "value": FLOOR_ALBEDO}}},
    }
    return {**d, **emitters}


def _to_mitsuba(mi, value):
    if isinstance(value, dict):
        return {k: _to_mitsuba(mi, v) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.shape == (4, 4):
        return mi.ScalarTransform4f(value.tolist())
    if isinstance(value, tuple) and value and value[0] == "look_at":
        _, o, t, u = value
        return mi.ScalarTransform4f().look_at(origin=list(o), target=list(t), up=list(u))
    return value


def load_scene(mi, d: dict):
    return mi.load_dict(_to_mitsuba(mi, d))
