"""The white reference of the calibration: a Spectralon panel's measured reflectance.

:func:`rig.reduce.reduce_run` calibrates every run against it by default, and the
simulator's white target (``spectralon()`` of its virtual samples) is a Lambertian with
the same curve, so a simulated run calibrates to its virtual sample. Data: ``rig/data/``
(grit-lab Spectralon panel model, MIT; see ``rig/data/README.md``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SPECTRALON_FILE = Path(__file__).with_name("data") / "spectralon_panel4_reflectance.txt"


def spectralon_reflectance() -> tuple[np.ndarray, np.ndarray]:
    """Measured diffuse reflectance of a Spectralon panel (grit-lab, MIT): (nm, values)."""
    data = np.loadtxt(SPECTRALON_FILE, delimiter=",", comments="#")
    return data[:, 0], data[:, 1]
