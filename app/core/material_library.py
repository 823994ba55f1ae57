"""The materials the application knows, with what a reviewer needs to judge each one.

The list is the pipeline's own registry (:func:`spectral.load_material` resolves a name
through ``spectral.brdf.library.REGISTERED``, then the bundled files) plus the material
files the user opened: measured ``.h5`` tables, RGL ``.bsdf`` and MDL ``.mbsdf`` files (the
foreign ones are imported by VMSC into our bands and registered under their path, so the
pipeline resolves them by that name). Each :class:`MaterialEntry` carries a display name
(the file stem, never a full path), its source, the angular grid step, the band count and
warnings (:mod:`app.core.material_lobe`). Swatches (:mod:`app.core.swatches`) are cached
by (material, :class:`~app.core.swatches.SwatchSpec`).

Qt-free; the library is read from the worker thread (swatches) and changed on the GUI
thread (``add_file``): its caches are plain dicts whose single reads and writes are atomic,
so the worst a race costs is one swatch computed twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from psygnal import Signal

import spectral
from app.core import stages
from app.core.material_lobe import specular_lobe
from app.core.swatches import Swatch, SwatchSpec, render_swatch
from spectral.brdf import library as registry

#: file suffix -> source label (what the tooltip says)
FILE_SOURCES = {".h5": "measured .h5", ".hdf5": "measured .h5", ".bsdf": "RGL file", ".mbsdf": "MDL file"}
BUILT_IN = "built-in"
COARSE = "grid too coarse for this lobe"
#: how a half/difference grid placed from the lobe reads (the grid text starts with it)
ADAPTIVE = "half-vector 3D (adaptive)"


@dataclass(frozen=True)
class MaterialEntry:
    """One material of the library (the data behind its swatch, tooltip and info line).

    Attributes
    ----------
    name : the pipeline's material name (a bundled/registered name, or a file path).
    display_name : what the user sees: the name, or a file's stem.
    source : "built-in", "RGL file", "MDL file" or "measured .h5".
    path : the file, for the tooltip (None for built-ins).
    grid_step_deg : the table's θ node spacing (degrees), None for an analytic material.
    grid : the grid in words ("isotropic 3D, θ 5°, Δφ 5°").
    n_bands : N.
    lobe_hwhm_deg : the specular lobe's half width at half maximum, None without a lobe.
    warnings : one line each (the user's words).
    """

    name: str
    display_name: str
    source: str
    path: str | None
    grid_step_deg: float | None
    grid: str
    n_bands: int
    lobe_hwhm_deg: float | None
    warnings: tuple[str, ...] = ()

    def info(self) -> str:
        """One line: source, grid, bands and warnings."""
        parts = [self.source, self.grid, f"{self.n_bands} bands", *self.warnings]
        return " · ".join(parts)

    def tooltip(self) -> str:
        lines = [self.display_name, f"Source: {self.source}"]
        if self.path:
            lines.append(f"File: {self.path}")
        lines += [f"Grid: {self.grid}", f"Bands: {self.n_bands}"]
        if self.lobe_hwhm_deg is not None and any(w.startswith(COARSE) for w in self.warnings):
            # an unresolved peak reads as wide as the grid's nodes allow, whatever its true width
            lines.append(f"Specular lobe: narrower than the grid resolves (reads {self.lobe_hwhm_deg:.1f}° "
                         "half width at half maximum: the grid's figure, not the material's)")
        elif self.lobe_hwhm_deg is not None:
            lines.append(f"Specular lobe: {self.lobe_hwhm_deg:.1f}° half width at half maximum")
        lines += [f"Warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def _step_deg(nodes) -> float:
    return float(np.degrees(np.max(np.diff(nodes)))) if len(nodes) > 1 else 90.0


def grid_text(grid) -> str:
    """A grid in words, e.g. "isotropic 3D, θ 5°, Δφ 5°" or "full 4D, θ 20°, φi 20°, φo 20°"."""
    if grid.kind == "isotropic3d":
        return f"isotropic 3D, θ {_step_deg(grid['theta_o']):g}°, Δφ {_step_deg(grid['dphi']):g}°"
    if grid.kind == "halfdiff3d":
        th = np.degrees(grid["theta_h"])
        return (f"{ADAPTIVE}, θh {th[1] - th[0]:.2g}° at the peak to "
                f"{_step_deg(grid['theta_h']):g}°, θd {_step_deg(grid['theta_d']):g}°, "
                f"φd {_step_deg(grid['phi_d']):g}°")
    return (f"full 4D, θ {_step_deg(grid['theta_o']):g}°, φi {_step_deg(grid['phi_i']):g}°, "
            f"φo {_step_deg(grid['phi_o']):g}°")


def describe(name: str, material, source: str, path: str | None = None) -> MaterialEntry:
    """The :class:`MaterialEntry` of a loaded material object."""
    display = Path(path).stem if path else name
    grid = getattr(material, "grid", None)
    n = int(np.shape(material.H)[0])
    if grid is None:
        return MaterialEntry(name, display, source, path, None, "analytic (no grid)", n, None)
    if grid.kind == "halfdiff3d":  # its θh nodes were placed from the lobe: resolved
        return MaterialEntry(name, display, source, path, round(_step_deg(grid["theta_d"]), 6),
                             grid_text(grid), n, None)
    lobe = specular_lobe(material)
    warnings = ()
    if lobe is not None and lobe.too_coarse:
        # an unresolved peak reads as half a step to a step wide whatever its true width
        warnings = (f"{COARSE} (θ step {lobe.step_deg:g}° > specular lobe half width "
                    f"{lobe.hwhm_deg:.1f}° at θi {lobe.theta_i_deg:g}°: the highlight falls between nodes)",)
    step = round(_step_deg(grid["theta_o"]), 6)
    return MaterialEntry(name, display, source, path, step, grid_text(grid), n,
                         None if lobe is None else lobe.hwhm_deg, warnings)


def load_file(path) -> object:
    """A material file as a material object: a measured ``.h5``, or an RGL/MDL file imported by VMSC."""
    suffix = Path(path).suffix.lower()
    if suffix not in FILE_SOURCES:
        raise spectral.SpectralError(f"{Path(path).name}: not a material file "
                                     f"(expected {', '.join(sorted(FILE_SOURCES))})")
    if FILE_SOURCES[suffix] == "measured .h5":
        return spectral.MeasuredBRDF.load(path)
    from spectral.brdf.importers import import_brdf

    return import_brdf(path)


def normalized(name: str) -> str:
    """A name compared case-, space- and separator-blind ("Red Satin" == "red_satin" == "red-satin")."""
    return "".join(ch for ch in str(name).casefold() if ch.isalnum())


class MaterialLibrary:
    """The known materials: the pipeline's registry plus the files the user opened."""

    changed = Signal()

    def __init__(self):
        self._files: list[str] = []
        self._entries: dict[str, MaterialEntry] = {}
        self._swatches: dict[tuple, Swatch] = {}
        self._materials: dict[str, object] = {}

    def names(self) -> list[str]:
        """Pipeline names: registered, bundled, then the user's files (in the order opened)."""
        built = [n for n in registry.REGISTERED if n not in self._files] + spectral.material_names()
        return list(dict.fromkeys(built + self._files))

    def add_file(self, path) -> str:
        """Open a material file (checked now: a bad file raises with one line) -> its name.

        Reading a foreign file takes seconds (the VMSC import): the GUI calls
        :func:`load_file` in a worker, then :meth:`add_loaded` on its own thread.
        """
        return self.add_loaded(path, load_file(path))

    def add_loaded(self, path, material) -> str:
        """Add a file :func:`load_file` read -> its pipeline name (the path)."""
        name = str(path)
        if name in self._files:
            return name
        source = FILE_SOURCES[Path(name).suffix.lower()]
        if source != "measured .h5":
            spectral.register_material(name, material)  # the pipeline resolves the path by name
        self._entries[name] = describe(name, material, source, name)
        self._materials[name] = material
        self._files.append(name)
        self.changed.emit()
        return name

    def entry(self, name: str) -> MaterialEntry:
        """The entry of a pipeline name (loaded and described on first use)."""
        if name not in self._entries:
            is_file = name in self._files or Path(name).suffix.lower() in FILE_SOURCES
            source = FILE_SOURCES.get(Path(name).suffix.lower(), BUILT_IN) if is_file else BUILT_IN
            self._entries[name] = describe(name, self.material(name), source, name if is_file else None)
        return self._entries[name]

    def display_name(self, name: str) -> str:
        """What the user sees for a pipeline name (a file's stem), without loading it."""
        return Path(name).stem if Path(name).suffix.lower() in FILE_SOURCES else name

    def entries(self) -> list[MaterialEntry]:
        return [self.entry(n) for n in self.names()]

    def swatch(self, name: str, spec: SwatchSpec) -> Swatch:
        """The swatch of ``name`` under ``spec`` (cached by both)."""
        key = (name, spec)
        if key not in self._swatches:
            self._swatches[key] = render_swatch(self.material(name), spec)
        return self._swatches[key]

    def material(self, name: str):
        """The material object of a pipeline name (read once: a file is read on first use)."""
        if name not in self._materials:
            self._materials[name] = stages.material(name)
        return self._materials[name]

    def card(self, name: str, spec: SwatchSpec) -> tuple[MaterialEntry, Swatch]:
        """Entry and swatch of ``name`` (what one row of the library panel shows; worker thread)."""
        return self.entry(name), self.swatch(name, spec)
