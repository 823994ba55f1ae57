"""Public-API name (README, DESIGN.md): ``from app.pipeline import Pipeline``.

The pipeline lives in :mod:`app.core.pipeline`; this module keeps the documented import
path working.
"""

from app.core.frame import Frame
from app.core.pipeline import Pipeline
from app.core.settings import CameraSpec, LightSpec, RenderSettings

__all__ = ["Pipeline", "Frame", "RenderSettings", "LightSpec", "CameraSpec"]
