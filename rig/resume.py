"""Continuing a run: the rig must still be the one the journal recorded.

A journal names the sample, the plan and the instrument of its run; a resume on another
(a different virtual sample after a reconnect, an edited plan, the spectroradiometer
instead of the camera) would reduce samples of two set-ups to one material file whose
metadata names the first. :func:`check_resume` refuses that with a message in the
operator's words. :class:`rig.runner.Runner` calls it on every journal that already holds
a plan, so the GUI's Continue and ``spectracad measure --resume`` share it.
"""

from __future__ import annotations

import json

from rig.errors import ResumeMismatch
from rig.plan import Plan

#: Plan.to_dict key -> what the operator calls it
PLAN_PARTS = {"grid": "angle grid", "angles": "poses", "bands": "bands",
              "hdr": "exposure bracketing", "reciprocal": "reciprocity",
              "white_every": "white-reference interval", "white_angles": "white-reference angles",
              "steps": "step order", "symmetry": "symmetry", "checks": "symmetry checks"}


def plan_differences(recorded: dict, plan: Plan) -> list[str]:
    """Operator names of the parts of ``plan`` that differ from the ``recorded`` plan dict."""
    current = json.loads(json.dumps(plan.to_dict()))
    return [label for key, label in PLAN_PARTS.items()
            if recorded.get(key) != current.get(key)]


def check_resume(journal, *, plan: Plan, sample: str | None = None,
                 instrument: str = "camera") -> None:
    """Raise :class:`rig.errors.ResumeMismatch` unless ``plan``, ``sample`` (None: not
    known, not checked) and ``instrument`` are those ``journal`` recorded."""
    recorded_sample = journal.meta("sample")
    if sample is not None and recorded_sample and sample != recorded_sample:
        raise ResumeMismatch(
            f"This run measured sample '{recorded_sample}'; the rig now holds '{sample}'. "
            "Load the original sample or start a new run.", field="sample",
            recorded=recorded_sample, current=sample)
    recorded_instrument = journal.meta("instrument", "camera")
    if instrument != recorded_instrument:
        raise ResumeMismatch(
            f"This run measured with the {recorded_instrument}; the rig now measures with the "
            f"{instrument}. Connect the original instrument or start a new run.",
            field="instrument", recorded=recorded_instrument, current=instrument)
    differs = plan_differences(journal.meta("plan") or {}, plan)
    if differs:
        raise ResumeMismatch(
            f"This run's plan differs from the one it started with ({', '.join(differs)}). "
            "Continue with the run's own plan or start a new run.", field="plan",
            recorded=journal.meta("plan"), current=plan.to_dict())
