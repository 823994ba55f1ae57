"""Reduction of a run (journal + store) to the spectral core's material file.

Signals: each sample is an ROI-mean dark-subtracted rate (DN/s). Per band b:

1. lamp drift: the white-reference signal ``w_b(t)`` is interpolated linearly in time
   between white steps (constant beyond the first and last);
2. calibration against the white reference (a Lambertian of known reflectance ρ_w(λ),
   measured at θi_w): its expected signal is ``k_b = H_b (ρ_w cos θi_w / π)``, so the
   calibrated signal is ``c_b = signal_b · k_b / w_b(t)``, i.e. ``c = H (f cos θi)`` as
   :class:`spectral.MeasuredBRDF` defines it (``calibration_scale`` stays 1; the
   per-band scale ``k_b / mean w_b`` is recorded in the provenance);
3. grid fill: each cell takes its pose's signal times ``plan.cell_factor`` (cos θi of
   the cell over that of the pose, for poses shared through reciprocity); cells the rig
   cannot reach (or a scene-driven plan skipped) take their nearest measured cell's value,
   and the provenance says how many;
4. symmetric plans (:mod:`rig.symmetry`): mirrored cells take their pose's signal like any
   other; the provenance says which cells are mirror copies (``cell_source``) and the
   verification poses are compared with their mirrored counterparts
   (``symmetry_check``, a :class:`rig.errors.RigWarning` when above the noise).

Spectroradiometer path: :func:`spectra_to_signals` converts radiance spectra through the
band model (VMSC, ``spectral.vmsc.spectra_to_bands``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import spectral
from rig.errors import RigError
from rig.journal import Journal, find_journal
from rig.kinematics import angles_to_vectors
from rig.plan import Plan
from rig.symmetry import check_symmetry, symmetry_provenance
from rig.white_reference import spectralon_reflectance


def white_expected(H: np.ndarray, reflectance: np.ndarray, theta_i: float) -> np.ndarray:
    """Expected calibrated signal (N,) of a Lambertian white: ``H (ρ cos θi / π)``.

    H : (N, M) band model; reflectance : (M,) on the same grid; theta_i : radians.
    """
    return np.asarray(H, float) @ (np.asarray(reflectance, float) * np.cos(theta_i) / np.pi)


def drift_reference(times: np.ndarray, white_times: np.ndarray,
                    white_signals: np.ndarray) -> np.ndarray:
    """White signal at ``times`` (linear in time between white steps, constant outside)."""
    order = np.argsort(white_times)
    return np.interp(times, np.asarray(white_times)[order], np.asarray(white_signals)[order])


def spectra_to_signals(radiance, white_radiance, white_reflectance, white_theta_i, H) -> np.ndarray:
    """Spectroradiometer path: radiance spectra -> band signals ``c = H (f cos θi)`` (VMSC).

    Parameters
    ----------
    radiance : (..., M) spectral radiance of the sample, ``L = E f cos θi``
    white_radiance : (M,) radiance of the white reference, ``L_w = E ρ_w cos θi_w / π``
    white_reflectance : (M,) ρ_w; white_theta_i : radians
    H : (N, M) the band model the material is written in (virtual camera H_v)
    """
    irradiance = np.pi * np.asarray(white_radiance, float) / (
        np.asarray(white_reflectance, float) * np.cos(white_theta_i))
    f_cos = np.asarray(radiance, float) / np.where(irradiance > 0, irradiance, np.inf)
    return spectral.vmsc.spectra_to_bands(H, f_cos)


def _fill_nearest(plan: Plan, values: np.ndarray) -> tuple[np.ndarray, int]:
    """Grid table (grid shape + (N,)) from per-pose values (P, N), nearest fill of gaps."""
    shape = plan.grid.shape
    cell_pose = plan.cell_pose.ravel()
    out = np.empty((cell_pose.size, values.shape[1]))
    hit = cell_pose >= 0
    out[hit] = values[cell_pose[hit]] * plan.cell_factor.ravel()[hit, None]
    if not hit.all():
        ti, pi_, to, po = (a.ravel() for a in plan.grid.cell_angles())
        feats = np.hstack([angles_to_vectors(ti, pi_), angles_to_vectors(to, po)])
        if plan.grid.kind == "isotropic3d":       # rotation-invariant features
            feats = np.c_[np.cos(ti), np.cos(to), np.sum(feats[:, :3] * feats[:, 3:], axis=1)]
        src, gaps = np.flatnonzero(hit), np.flatnonzero(~hit)
        _, k = cKDTree(feats[src]).query(feats[gaps])      # nearest in feature space
        near = src[k]
        out[gaps] = out[near] * (np.cos(ti[gaps]) / np.cos(ti[near]))[:, None]
    return out.reshape(shape + (values.shape[1],)), int((~hit).sum())


def calibrated_pose_signals(journal: Journal, plan: Plan, H: np.ndarray,
                            white_reflectance: np.ndarray, *, with_variance: bool = False):
    """Drift-corrected, white-calibrated signals per pose (P, n_plan_bands) and a report
    (and, ``with_variance``, the signals' variances (P, n_plan_bands), same scale)."""
    samples = journal.samples()
    bands = list(plan.bands)
    col = {b: j for j, b in enumerate(bands)}
    white = {b: ([], []) for b in bands}
    for s in samples:
        if s.pose < 0:
            white[s.band][0].append(s.timestamp)
            white[s.band][1].append(s.signal)
    if any(len(w[0]) == 0 for w in white.values()):
        raise RigError("no white-reference measurement for some bands: cannot calibrate")
    known = white_expected(H[bands], white_reflectance, plan.white_angles[0])
    values = np.full((plan.n_poses, len(bands)), np.nan)
    variances = np.full_like(values, np.nan)
    for s in samples:
        if s.pose >= 0:
            gain = known[col[s.band]] / drift_reference(s.timestamp, *white[s.band])
            values[s.pose, col[s.band]] = s.signal * gain
            variances[s.pose, col[s.band]] = s.var * gain**2
    missing = int(np.isnan(values).sum())
    if missing:
        raise RigError(f"run incomplete: {missing} pose x band samples missing; resume it first")
    mean_white = np.array([np.mean(white[b][1]) for b in bands])
    drift = np.array([np.ptp(white[b][1]) / np.mean(white[b][1]) for b in bands])
    report = {"band_scale": (known / mean_white).tolist(), "white_signal_mean": mean_white.tolist(),
              "white_drift_peak_to_peak": drift.tolist(), "n_white_steps": len(white[bands[0]][0])}
    return (values, report, variances) if with_variance else (values, report)


def reduce_run(run_dir, bands=None, *, white_reflectance=None,
               name: str = "") -> spectral.MeasuredBRDF:
    """The material of a (complete) run directory.

    Parameters
    ----------
    run_dir : run directory or its journal file
    bands : spectral.BandModel of the rig (default: the one recorded in the journal, else
        ``BandModel.default()``)
    white_reflectance : (M,) reflectance of the white reference on the band grid
        (default: the Spectralon panel data of :mod:`rig.white_reference`)
    """
    from spectral.brdf.grid import AngleGrid as SpectralGrid

    run_dir = find_journal(run_dir)
    with Journal(run_dir) as journal:
        plan = Plan.from_dict(journal.meta("plan"))
        band_meta = journal.meta("bands")
        H, wl, centers = _band_arrays(bands, band_meta)
        rho = _white_reflectance(white_reflectance, wl)
        values, report, variances = calibrated_pose_signals(journal, plan, H, rho,
                                                            with_variance=True)
        table, n_filled = _fill_nearest(plan, values)
        provenance = _provenance(journal, plan, report, n_filled)
        provenance["symmetry_check"] = check_symmetry(plan, values, variances)
    grid = SpectralGrid(plan.grid.kind, dict(plan.grid.nodes))
    sel = list(plan.bands)
    return spectral.MeasuredBRDF(
        signals=table.astype(np.float32), grid=grid, band_wavelengths=wl, H=H[sel],
        band_centers_nm=centers[sel], calibration_scale=1.0,
        isotropic=plan.grid.kind == "isotropic3d", reciprocal=plan.reciprocal,
        provenance=provenance, name=name or str(provenance.get("sample", "measured")))


def _band_arrays(bands, band_meta):
    if bands is not None:
        return (np.asarray(bands.H, float), np.asarray(bands.wavelengths, float),
                np.asarray(bands.centers_nm, float))
    if band_meta is not None:
        return (np.asarray(band_meta["H"], float), np.asarray(band_meta["wavelengths"], float),
                np.asarray(band_meta["centers_nm"], float))
    b = spectral.BandModel.default()
    return np.asarray(b.H, float), np.asarray(b.wavelengths, float), np.asarray(b.centers_nm, float)


def _white_reflectance(value, wavelengths: np.ndarray) -> np.ndarray:
    if value is not None:
        return np.asarray(value, float)
    nm, r = spectralon_reflectance()
    return np.interp(wavelengths, nm, r)


def _provenance(journal: Journal, plan: Plan, report: dict, n_filled: int) -> dict:
    steps = journal.steps()
    samples = journal.samples()
    return {
        "source": "spectracad rig", "run_dir": str(Path(journal.run_dir).resolve()),
        "sample": journal.meta("sample"), "seed": journal.meta("seed"),
        "rig": json.dumps(journal.meta("config")), "plan_order": plan.order,
        "plan": json.dumps({"grid": plan.grid.to_dict(), "bands": list(plan.bands),
                            "reciprocal": plan.reciprocal, "n_poses": plan.n_poses,
                            "hdr": plan.to_dict()["hdr"], "white_every": plan.white_every}),
        "exposure_ladder": {"base_s": plan.hdr.start_s, "factor": plan.hdr.factor},
        "exposures": json.dumps([[s.pose, s.band, list(s.exposures)] for s in samples]),
        "time_start": steps[0][2] if steps else None, "time_end": steps[-1][3] if steps else None,
        "created": journal.meta("created"), "cells_filled_nearest": n_filled,
        "calibration": report, **symmetry_provenance(plan),
    }
