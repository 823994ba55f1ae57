"""CAD: loading, tessellation, cameras and lights, ray casting to G-buffers.

No Qt, no PyVista, no spectral code: geometry only.
"""

from cad.errors import CADError, CADLoadError, CADWarning
from cad.gbuffer import GBuffer
from cad.mesh import Mesh

__all__ = ["CADError", "CADLoadError", "CADWarning", "GBuffer", "Mesh"]
from cad.camera import Camera, OrthographicCamera  # noqa: E402
from cad.lights import DirectionalLight, PointLight  # noqa: E402
from cad.raycast import Tracer, raycast  # noqa: E402
from cad.views import VIEW_NAMES, standard_view  # noqa: E402

__all__ += ["Camera", "OrthographicCamera", "DirectionalLight", "PointLight", "Tracer", "raycast",
            "VIEW_NAMES", "standard_view"]
from cad.load import load  # noqa: E402
from cad.lod import MeshCache, deflection_for  # noqa: E402
from cad.scene import Part, Scene  # noqa: E402
from cad.tessellate import tessellate  # noqa: E402

__all__ += ["load", "tessellate", "deflection_for", "MeshCache", "Scene", "Part"]
