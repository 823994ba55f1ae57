"""CAD: loading, tessellation, cameras and lights, ray casting to G-buffers.

No Qt, no PyVista, no spectral code: geometry only.
"""

from cad.bounce import Reflectors, bounce_lights, irradiance_at, reflectors
from cad.camera import Camera, OrthographicCamera, pixel_jitter
from cad.emitters import AREA_LIGHTS, RectLight, SphereLight
from cad.environment import EnvironmentLight
from cad.errors import CADError, CADLoadError, CADWarning
from cad.floor import with_booth_walls, with_floor
from cad.gbuffer import GBuffer
from cad.lights import DirectionalLight, PointLight
from cad.load import load
from cad.lod import MeshCache, deflection_for
from cad.mesh import Mesh, concat_meshes
from cad.raycast import Tracer, raycast
from cad.scene import Part, Scene
from cad.tessellate import tessellate
from cad.views import VIEW_NAMES, standard_view

#: Lights integrated over passes: each pass ray casts ``light.samples(1, start=p)``.
SAMPLED_LIGHTS = (*AREA_LIGHTS, EnvironmentLight)

__all__ = [
    "AREA_LIGHTS", "CADError", "CADLoadError", "CADWarning", "Camera", "DirectionalLight",
    "EnvironmentLight", "GBuffer", "MeshCache", "Mesh", "OrthographicCamera", "Part", "PointLight",
    "RectLight", "Reflectors", "SAMPLED_LIGHTS", "Scene", "SphereLight", "Tracer", "VIEW_NAMES",
    "bounce_lights", "concat_meshes", "deflection_for", "irradiance_at", "load", "pixel_jitter",
    "raycast", "reflectors", "standard_view", "tessellate", "with_booth_walls", "with_floor",
]
