"""The ``--scene`` file of ``spectracad measure``: G-buffer angles read as untrusted input."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

#: arrays a --scene file must hold (radians, broadcastable), as GBuffer.save_npz writes them
SCENE_ANGLES = ("theta_i", "phi_i", "theta_o", "phi_o")
#: largest --scene file read (bytes): a 4K G-buffer with 8 lights is about 1 GB uncompressed
MAX_SCENE_BYTES = 2 << 30


def read_scene_angles(path) -> tuple:
    """(theta_i, phi_i, theta_o, phi_o, hit or None) of a ``--scene`` .npz, checked.

    Refuses a file that is not an npz archive, lacks a key, holds non-numeric, object or
    unbroadcastable arrays. Non-finite angles are allowed (missed pixels; the histogram
    skips them), so NaN costs cells nothing instead of breaking the plan.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--scene {p}: not a regular file")
    if not zipfile.is_zipfile(p):
        raise ValueError(f"--scene {p}: not an .npz archive (as written by render --gbuffer-out)")
    try:
        with np.load(p, allow_pickle=False) as g:
            missing = [k for k in SCENE_ANGLES if k not in g.files]
            if missing:
                raise ValueError(f"--scene {p}: missing arrays {', '.join(missing)} (expected "
                                 f"{', '.join(SCENE_ANGLES)} and optionally hit, as written "
                                 f"by render --gbuffer-out)")
            _check_scene_sizes(p, g)
            arrays = [g[k] for k in SCENE_ANGLES]
            hit = g["hit"] if "hit" in g.files else None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        if str(exc).startswith("--scene"):
            raise
        raise ValueError(f"--scene {p}: not a G-buffer .npz ({type(exc).__name__}: {exc})") from exc
    return _checked_scene(p, arrays, hit)


def _check_scene_sizes(path, archive) -> None:
    total = sum(info.file_size for info in archive.zip.infolist()) if archive.zip else 0
    if total > MAX_SCENE_BYTES:
        raise ValueError(f"--scene {path}: {total} bytes uncompressed, more than the "
                         f"{MAX_SCENE_BYTES} a scene file may hold")


def _checked_scene(path, arrays: list, hit) -> tuple:
    for name, a in zip((*SCENE_ANGLES, "hit"), (*arrays, hit), strict=True):
        if a is not None and a.dtype.kind not in "biuf":
            raise ValueError(f"--scene {path}: {name} has dtype {a.dtype}, expected numbers")
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays if a is not None))
        if hit is not None and np.broadcast_shapes(shape, hit.shape) != shape:
            raise ValueError("hit")
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(SCENE_ANGLES, arrays, strict=True))
        raise ValueError(f"--scene {path}: arrays of incompatible shapes ({shapes}"
                         f"{f', hit {hit.shape}' if hit is not None else ''})") from None
    return (*arrays, None if hit is None else hit.astype(bool))
