"""Public-API names (README): ``app.stages.register_material``, ``app.stages.wavelength_grid``.

The stages live in :mod:`app.core.stages`; the material registry is ``spectral.brdf.library``'s.
"""

from app.core.stages import register_material, wavelength_grid

__all__ = ["register_material", "wavelength_grid"]
