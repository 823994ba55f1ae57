"""Former home of the spectroradiometer acquisition; its names, kept working.

The spectroradiometer instrument, its plans and its journal mark now live in
:mod:`rig.spectroradiometer`; the simulated run :func:`run_simulated_spectro` in the
simulation entry point :mod:`rig.simulate` (the one module that builds the simulator).
Production code imports neither this module nor :mod:`rig.simulate`.
"""

from rig.simulate import run_simulated_spectro
from rig.spectroradiometer import (
    INSTRUMENT,
    SPECTRUM_CHANNEL,
    SpectroradiometerInstrument,
    describe_spectro_plan,
    estimate_spectro_duration,
    mark_journal,
    spectro_plan,
    spectrum_name,
)

__all__ = ["INSTRUMENT", "SPECTRUM_CHANNEL", "SpectroradiometerInstrument",
           "describe_spectro_plan", "estimate_spectro_duration", "mark_journal",
           "run_simulated_spectro", "spectro_plan", "spectrum_name"]
