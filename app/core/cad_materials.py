"""The first materials of a CAD file's parts: its material names, else the nearest colour.

A STEP file names a material (XCAF ``material name``) and a colour per part. A part whose
material name is a library material (compared case-, space- and separator-blind, see
:func:`app.core.material_library.normalized`) wears it; any other part with a colour wears
the library material whose swatch patch (:mod:`app.core.swatches`, under :data:`MATCH_SPEC`:
D65, sRGB) is nearest to that colour in CIELAB (CIEDE2000 ΔE); a part with neither keeps the
render's material. Each choice says why in one line, e.g.
``part nut_1: CAD colour #ff0000 → 'red-satin' (ΔE 31.4)``.

Colours are compared under D65 because a CAD colour is an sRGB value (D65 white); the
swatch under the current illuminant is for looking at, not for matching.

>>> round(float(linear_rgb_to_Lab((1.0, 1.0, 1.0))[0]), 6)
100.0
>>> hex_of_linear((1.0, 0.0, 0.0))
'#ff0000'
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

import spectral
from app.core.material_library import normalized
from app.core.swatches import SwatchSpec

#: the swatch spec CAD colours are matched under (a CAD colour is sRGB: D65 white)
MATCH_SPEC = SwatchSpec(illuminant="D65", profile="sRGB", size=8)


@dataclass(frozen=True)
class Choice:
    """The first material of one part and why it was chosen.

    Attributes
    ----------
    part : part name.
    material : the library's pipeline name.
    display_name : what the user sees for ``material``.
    rule : "name" (the CAD material name matched) or "colour" (nearest colour).
    cad_name : the CAD material name, or None.
    cad_hex : the CAD colour "#rrggbb" (sRGB), or None.
    delta_e : CIEDE2000 between the CAD colour and the material's patch (rule "colour").
    """

    part: str
    material: str
    display_name: str
    rule: str
    cad_name: str | None = None
    cad_hex: str | None = None
    delta_e: float | None = None

    def line(self) -> str:
        """One line for the log and the library panel."""
        if self.rule == "name":
            return f"part {self.part}: CAD material '{self.cad_name}' → '{self.display_name}'"
        return f"part {self.part}: CAD colour {self.cad_hex} → '{self.display_name}' (ΔE {self.delta_e:.1f})"


def linear_rgb_to_XYZ(rgb) -> np.ndarray:
    """XYZ (..., 3), white Y = 100, of linear sRGB (..., 3) in [0, 1]."""
    M = spectral.colorimetry.XYZ_to_RGB_matrix("sRGB")
    rgb = np.asarray(rgb, float)
    return 100.0 * np.linalg.solve(M, rgb.reshape(-1, 3).T).T.reshape(rgb.shape)


def linear_rgb_to_Lab(rgb) -> np.ndarray:
    """CIELAB (..., 3) of linear sRGB (..., 3), relative to the sRGB white (D65)."""
    return spectral.colorimetry.XYZ_to_Lab(linear_rgb_to_XYZ(rgb), linear_rgb_to_XYZ((1.0, 1.0, 1.0)))


def hex_of_linear(rgb) -> str:
    """"#rrggbb" of a linear sRGB colour (what a CAD program shows)."""
    encoded = spectral.colorimetry.encode_sRGB(np.clip(np.asarray(rgb, float), 0.0, 1.0))
    return "#" + "".join(f"{int(round(float(v) * 255)):02x}" for v in encoded)


def patch_Lab(patch_XYZ: Mapping[str, np.ndarray], spec: SwatchSpec = MATCH_SPEC) -> dict[str, np.ndarray]:
    """CIELAB of swatch patches (name -> XYZ (3,), white Y = 100) relative to ``spec``'s illuminant."""
    wl = spectral.wavelengths.WAVELENGTHS
    white = spectral.colorimetry.illuminant_white_XYZ(spectral.illuminant(spec.illuminant, wl), wl)
    return {name: spectral.colorimetry.XYZ_to_Lab(np.asarray(xyz, float), white)
            for name, xyz in patch_XYZ.items()}


def nearest(Lab, candidates: Mapping[str, np.ndarray]) -> tuple[str, float]:
    """(name, CIEDE2000) of the candidate Lab (3,) nearest to ``Lab`` (3,); ties: first listed."""
    names = list(candidates)
    if not names:
        raise ValueError("no library material to match a colour against")
    table = np.stack([candidates[n] for n in names])
    dE = spectral.colorimetry.delta_E00(np.asarray(Lab, float)[None], table)
    k = int(np.argmin(dE))
    return names[k], float(dE[k])


def by_name(cad_name: str | None, names: Iterable[str], display_name) -> str | None:
    """The library name whose display name equals the CAD material name (:func:`normalized`)."""
    if not cad_name:
        return None
    wanted = normalized(cad_name)
    return next((n for n in names if normalized(display_name(n)) == wanted), None)


def first_choices(parts, library, spec: SwatchSpec = MATCH_SPEC) -> list[Choice]:
    """The :class:`Choice` of every part with a known material name or a colour.

    Parameters
    ----------
    parts : ``cad.Part``-likes with ``.name``, ``.color`` (linear RGB (3,) or None) and
        ``.material`` (str or None).
    library : a :class:`~app.core.material_library.MaterialLibrary` (its swatches are cached).
    spec : the swatch spec the patches are rendered with (D65, sRGB by default).
    """
    names = library.names()
    choices, lab = [], None
    for part in parts:
        match = by_name(getattr(part, "material", None), names, library.display_name)
        if match is not None:
            choices.append(Choice(part.name, match, library.display_name(match), "name",
                                  cad_name=part.material))
        elif part.color is not None:
            if lab is None:  # patches only when a colour needs them (loading every material)
                lab = patch_Lab({n: library.swatch(n, spec).patch_XYZ for n in names}, spec)
            name, dE = nearest(linear_rgb_to_Lab(part.color), lab)
            choices.append(Choice(part.name, name, library.display_name(name), "colour",
                                  cad_name=getattr(part, "material", None), cad_hex=hex_of_linear(part.color),
                                  delta_e=dE))
    return choices


def material_map(choices: Iterable[Choice]) -> dict[str, str]:
    """Part -> material of the choices (the scene model's ``material_map``)."""
    return {c.part: c.material for c in choices}
