"""Pre-flight checks of an acquisition, run before the first move.

A measurement lasts hours; a fault that only shows at the end (an output folder that
cannot be written, a full disk, a pose outside a stage's travel) must stop it before it
starts. :func:`preflight` checks, in order:

1. the ``--out`` folder exists (or can be created) and a file can be written in it;
2. the run directory can be written;
3. the run directory's file system has room for the estimated data volume
   (:func:`estimate_bytes`, with a 2x margin), and the ``--out`` folder's, when it is
   another file system, for the material file (:func:`material_bytes`);
4. every pose of the plan and the white-reference pose lie within the stages' limits
   (``[geometry] limits_deg`` of the configuration).

Once the ports are open, :func:`check_answering` asks every device for its state (stage
status ``Q:``, turret position; the PR-655 answered its remote-mode handshake when it was
opened) before homing. Every refusal is one :class:`rig.errors.OperatorError` line.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from rig.errors import OperatorError
from rig.kinematics import AXES

#: journal bytes per sample row and per step row (SQLite, JSON columns), measured order
ROW_BYTES, STEP_BYTES = 400, 600
#: material file bytes per pose and band (float64 signal + variance + provenance share)
MATERIAL_BYTES = 32
#: bytes of one stored raw frame when the configuration names no ROI (2048² 16-bit)
FRAME_BYTES = 2048 * 2048 * 2
#: free space required: the estimate times this margin
SPACE_MARGIN = 2.0


def estimate_bytes(plan, config, *, store_images: bool = False) -> int:
    """Estimated data volume of ``plan`` (bytes): journal + material (+ raw frames)."""
    n = plan.n_measurements
    total = n * ROW_BYTES + len(plan.steps) * STEP_BYTES
    total += material_bytes(plan)
    if store_images:
        frame = FRAME_BYTES if config.roi is None else int(config.roi[2] * config.roi[3] * 2)
        total += n * int(plan.hdr.max_frames) * frame
    return int(total)


def material_bytes(plan) -> int:
    """Estimated size of the material file of ``plan`` (bytes)."""
    return int(plan.n_poses * max(len(plan.bands), 101) * MATERIAL_BYTES)


def _check_out_space(plan, out_dir: Path, run_dir) -> None:
    """The --out folder on another file system than the run directory needs room for the
    material file (on the same one, the run directory's check counted it)."""
    if out_dir.stat().st_dev == Path(run_dir).stat().st_dev:
        return
    need, free = material_bytes(plan), shutil.disk_usage(out_dir).free
    if free < SPACE_MARGIN * need:
        raise OperatorError(f"not enough free space for the material file in {out_dir}: "
                            f"about {_mb(need)} (x{SPACE_MARGIN:g} margin required), "
                            f"{_mb(free)} free: free some space or choose another --out "
                            "(nothing was moved)")


def _probe(folder: Path, what: str, hint: str) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=".spectracad-write-test-", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        reason = (exc.strerror or str(exc)).lower()
        raise OperatorError(f"{what} {folder} cannot be written ({reason}): {hint}") from None


def _mb(n: float) -> str:
    return f"{n / 1e6:.1f} MB"


def check_limits(plan, geometry, white=None) -> None:
    """Refuse a plan with a pose (or the white reference) outside the stages' limits."""
    stages = np.asarray(plan.stages, float).reshape(-1, 4)
    if white is not None:
        stages = np.vstack([stages, np.asarray(white, float).reshape(1, 4)])
    ok = geometry.within_limits(stages)
    if not np.all(ok):
        i = int(np.flatnonzero(~ok)[0])
        pose = "the white reference" if white is not None and i == len(stages) - 1 else \
            f"pose {i}"
        axes = {a: round(float(v), 3) for a, v in zip(AXES, stages[i], strict=True)}
        raise OperatorError(f"{pose} {axes} lies outside the stage limits "
                            f"{dict(geometry.limits_deg)} of the rig configuration: build the "
                            "plan with this configuration's [geometry]")


def preflight(plan, config, *, out, run_dir, store_images: bool = False,
              resume: bool = False) -> str:
    """Run the checks of the module docstring; returns the one-line summary.

    Raises
    ------
    OperatorError
        The first check that fails, naming what to change.
    """
    from rig.ordering import white_stage

    out_dir = Path(out).resolve().parent
    _probe(out_dir, "the --out folder", "choose another --out (nothing was moved)")
    # a resume continues in its own directory: the way out is a copy on another disk
    where = ("copy the run directory to another disk (cp -a RUN_DIR NEW) and resume the copy"
             if resume else "choose another --run-dir")
    _probe(Path(run_dir), "the run directory", f"{where} (nothing was moved)")
    need = estimate_bytes(plan, config, store_images=store_images)
    free = shutil.disk_usage(run_dir).free
    if free < SPACE_MARGIN * need:
        raise OperatorError(f"not enough free space for {run_dir}: the run needs about "
                            f"{_mb(need)} (estimated data volume, x{SPACE_MARGIN:g} margin "
                            f"required), {_mb(free)} free: free some space or {where} "
                            "(nothing was moved)")
    _check_out_space(plan, out_dir, run_dir)
    white = white_stage(plan) if plan.n_white_samples else None
    check_limits(plan, config.geometry, white)
    return (f"pre-flight: {out_dir} writable; {_mb(free)} free for about {_mb(need)} of data; "
            f"{plan.n_poses} poses within the stage limits")


def check_answering(devices) -> None:
    """Ask each opened device for its state (no motion); one line naming the silent one."""
    from rig.errors import RigError

    asks = [("light stage controller", getattr(devices, "light_stage", None), "status"),
            ("sample stage controller", getattr(devices, "sample_stage", None), "status"),
            ("filter turret", getattr(devices, "filters", None), "position")]
    for label, device, query in asks:
        if device is None:
            continue
        try:
            getattr(device, query)()
        except RigError as exc:
            port = getattr(getattr(device, "t", None), "url", "") or ""
            raise OperatorError(f"the {label}{' on ' + str(port) if port else ''} does not "
                                f"answer ({exc}): check its cable and power (nothing was "
                                "moved)") from None
