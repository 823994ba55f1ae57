"""CAD: loading, tessellation, cameras and lights, ray casting to G-buffers.

No Qt, no PyVista, no spectral code: geometry only.
"""

from cad.errors import CADError, CADLoadError, CADWarning
from cad.gbuffer import GBuffer
from cad.mesh import Mesh

__all__ = ["CADError", "CADLoadError", "CADWarning", "GBuffer", "Mesh"]
