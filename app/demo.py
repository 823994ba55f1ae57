"""The bundled demo scene: its part, the materials its parts wear, and how to recognise it.

Qt-free: ``spectracad demo``, the GUI (which opens it by default) and the benchmarks all
describe the demo through :data:`DEMO`.

>>> DEMO.part.name
'demo_part.step'
>>> DEMO.materials_for(["body", "grip", "spout"])
{'grip': 'matte-paint'}
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from types import MappingProxyType


def demo_part() -> Path:
    """The demo part (STEP) shipped in ``resources/demo``."""
    import resources

    return resources.path("demo", "demo_part.step")


@dataclass(frozen=True)
class DemoScene:
    """A bundled scene: a part file and the materials of its named parts.

    The part named in none of ``part_materials`` (the body) wears the material of the
    render settings (``--material``, the GUI's material choice).
    """

    part: Path
    part_materials: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "part_materials", MappingProxyType(dict(self.part_materials)))

    def is_scene(self, path: str | PathLike) -> bool:
        """True when ``path`` names this scene's part file (after resolving links)."""
        return Path(path).resolve() == self.part.resolve()

    def materials_for(self, part_names: Iterable[str]) -> dict[str, str]:
        """The per-part materials of those of ``part_names`` this scene assigns one."""
        names = set(part_names)
        return {part: mat for part, mat in self.part_materials.items() if part in names}


#: Materials of the demo part's other parts; the body takes ``--material``.
DEMO_MATERIALS = {"grip": "matte-paint", "button": "glossy-plastic", "lens_ring": "metal",
                  "lens": "glossy-plastic"}

#: The demo scene.
DEMO = DemoScene(demo_part(), DEMO_MATERIALS)


def scene_materials(path: str | PathLike, part_names: Iterable[str]) -> dict[str, str]:
    """The per-part materials a file opens with: the demo's for the demo part, else none."""
    return DEMO.materials_for(part_names) if DEMO.is_scene(path) else {}
