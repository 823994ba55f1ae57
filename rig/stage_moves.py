"""The stage moves of a plan step: confirmed positions, with bounded recovery.

A step's pose is reached by starting an absolute move on every stage controller, then
waiting for each and confirming its position with ``Q:``
(:meth:`rig.drivers.sigmakoki_shot702.MoveStatus.wait`: readings until two agree, since a
corrupted digit is valid ASCII). What the runner does when a move cannot be confirmed:

- **position not confirmed** (two agreeing readings differ from the target, the readings
  never agree, or ``G:`` was not executed): the absolute move is commanded again, at most
  :attr:`MoveBudget.recommands` times. An absolute move is safe to repeat. An unanswered
  ready poll (``!:``) is waited for again, from the same budget.
- **positions read for the checks** (after the move, after the measurement): a
  confirmation that fails is read again (:func:`confirmed_positions`), so a corrupted
  reading never re-measures a step.
- **limit switch** (the stage stopped on a switch inside the planned travel: an obstacle,
  a snagged cable, a missed step against the switch): the pulse count of that controller
  is no longer trusted, so it is homed (``H:``, the run's logical origin is the mechanical
  home) and the move commanded again, at most :attr:`MoveBudget.rehomes` times per
  controller and step. A second trip in the same step is taken as a persistent obstacle:
  the error reaches the runner, which retries the step and then pauses for the operator.

Every recovery is a ``retry`` entry in the controller's exchange history
(:meth:`rig.transport.Transport.log_retry`). Nothing is measured before every controller
reports its target, so a move that is never confirmed is never recorded.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

from rig.errors import DeviceTimeout, LimitSwitchError, PositionMismatch, ProtocolError

log = logging.getLogger("rig.stage_moves")

#: wall-clock bound (s) of one move
MOVE_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class MoveBudget:
    """Bounds of the recovery of one step's move, per controller.

    Attributes
    ----------
    recommands : int
        Re-commands of a move whose position was not confirmed.
    rehomes : int
        Homings after a limit switch (each followed by a re-command).
    """

    recommands: int = 2
    rehomes: int = 1


#: the runner's default budget
DEFAULT_BUDGET = MoveBudget()


def move_stages(stages: Mapping[str, object], targets: Mapping[str, tuple[float, float]],
                budget: MoveBudget = DEFAULT_BUDGET, timeout: float = MOVE_TIMEOUT_S) -> dict:
    """Move every controller to its target (degrees, both axes) and confirm the positions.

    Parameters
    ----------
    stages : controller name -> Shot702 driver
    targets : controller name -> (axis 1, axis 2) target, degrees
    budget : recovery bounds (:class:`MoveBudget`)
    timeout : wall-clock bound of one move (s)

    Returns
    -------
    dict : controller name -> confirmed :class:`StageStatus` at the target

    Raises
    ------
    LimitSwitchError, PositionMismatch, ProtocolError
        When the budget is spent (the runner retries the step, then pauses).
    """
    started = {name: _start(stages[name], deg) for name, deg in targets.items()}  # in parallel
    return {name: settle(stages[name], deg, started[name], budget, timeout)
            for name, deg in targets.items()}


def _start(stage, deg):
    try:
        return stage.move_absolute_deg("W", deg)
    except ProtocolError as exc:     # G: refused or unanswered after the driver's retries
        stage.t.log_retry(f"move to {deg} not started ({exc}): re-command")
        return None


def settle(stage, deg: tuple[float, float], status, budget: MoveBudget = DEFAULT_BUDGET,
           timeout: float = MOVE_TIMEOUT_S):
    """Wait for the move ``status`` (None: not started) of ``stage`` to ``deg`` and confirm
    it, re-commanding / re-homing within ``budget``; returns the confirmed status."""
    recommands, rehomes = budget.recommands, budget.rehomes
    while True:
        try:
            if status is None:
                status = stage.move_absolute_deg("W", deg)
            return status.wait(timeout)
        except LimitSwitchError as exc:
            if rehomes <= 0:
                raise
            rehomes -= 1
            stage.t.log_retry(f"limit switch on axis {exc.axis} at {exc.reached_deg:g} deg "
                              f"(target {exc.target_deg:g}): home, then re-command")
            stage.home(timeout=timeout)
        except DeviceTimeout as exc:     # the ready poll went unanswered: wait again
            if recommands <= 0 or status is None:
                raise
            recommands -= 1
            stage.t.log_retry(f"move to {deg}: no ready reply ({exc}): wait again")
            continue
        except (PositionMismatch, ProtocolError) as exc:
            if recommands <= 0:
                raise
            recommands -= 1
            stage.t.log_retry(f"move to {deg} not confirmed ({exc}): re-command")
        status = None


def confirmed_positions(stages: Mapping[str, object], axes: Mapping[str, tuple[str, str]],
                        attempts: int = 3) -> dict[str, float]:
    """Axis name -> position (degrees) of every controller, each confirmed by agreeing
    ``Q:`` readings (:meth:`Shot702.confirmed_status`), the confirmation tried up to
    ``attempts`` times (a re-read, not a re-measurement of the step)."""
    out: dict[str, float] = {}
    for name, names in axes.items():
        out.update(zip(names, _confirmed(stages[name], attempts).positions_deg, strict=True))
    return out


def _confirmed(stage, attempts: int):
    for k in range(attempts):
        try:
            return stage.confirmed_status()
        except (ProtocolError, DeviceTimeout) as exc:   # readings never agreed / no reply
            if k + 1 >= attempts:
                raise
            stage.t.log_retry(f"position not confirmed ({exc}): read again")
    raise ValueError(f"attempts must be >= 1, got {attempts}")


def check_position(axes, target, here: Mapping[str, float], pulses_per_degree: Mapping[str, float],
                   when: str) -> None:
    """Raise :class:`PositionMismatch` unless every axis reads its target (deg) within half
    a pulse (``pulses_per_degree`` per axis): a wrong position is never recorded."""
    wrong = {a: (float(t), float(here[a])) for a, t in zip(axes, target, strict=True)
             if abs(here[a] - t) > 0.5 / pulses_per_degree[a] + 1e-9}
    if wrong:
        raise PositionMismatch(f"stage position {when}: axis -> (target, reported) {wrong}",
                               expected=tuple(float(t) for t in target),
                               actual=tuple(float(here[a]) for a in axes))
