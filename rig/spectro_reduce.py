"""Reduction of a spectroradiometer run: spectral BRDF samples, then VMSC to the N bands.

Per pose p with stored radiance L_p(λ) at time t_p and the white reference (a Lambertian
of reflectance ρ_w(λ) at θi_w) read at times t_w:

1. lamp drift: the white radiance L_w(λ, t) is interpolated linearly in time between
   white steps, wavelength by wavelength (constant beyond the first and last);
2. spectral BRDF on the instrument's grid: the irradiance is E = π L_w / (ρ_w cos θi_w),
   so ``f_p(λ) = L_p / (E cos θi_p)`` (sr⁻¹), the lamp cancelling wavelength by wavelength;
3. VMSC (DESIGN.md, ``c_v = H_v s`` for spectra): ``f cos θi`` resampled onto the band
   model's grid and projected, ``c = H (f cos θi)`` (:func:`spectral.vmsc.spectra_to_bands`),
   the signal :class:`spectral.MeasuredBRDF` stores; the grid is filled as for the camera
   (:func:`rig.reduce._fill_nearest`).

The spectral samples themselves are kept in the material file, group
``/spectral_samples`` (:func:`write_spectral_samples`; the material reader ignores it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

import spectral
from rig.errors import RigError
from rig.journal import Journal, find_journal
from rig.plan import Plan
from rig.reduce import _band_arrays, _fill_nearest, _provenance, _white_reflectance
from rig.store import ImageStore

GROUP = "spectral_samples"


@dataclass(frozen=True)
class SpectralSamples:
    """Spectral BRDF samples of a spectroradiometer run.

    Attributes
    ----------
    wavelengths : (K,) nm, the instrument's grid
    brdf : (P, K) f(λ) per pose, sr⁻¹
    angles : (P, 4) theta_i, phi_i, theta_o, phi_o of the poses, radians
    times : (P,) reading times (run clock, s)
    white_radiance : (W, K) white-reference radiance, W sr⁻¹ m⁻² nm⁻¹
    white_times : (W,) their times (s)
    provenance : dict of plain values
    """

    wavelengths: np.ndarray
    brdf: np.ndarray
    angles: np.ndarray
    times: np.ndarray
    white_radiance: np.ndarray
    white_times: np.ndarray
    provenance: dict = field(default_factory=dict)


def white_at(times, white_times, white_radiance) -> np.ndarray:
    """White radiance (P, K) at ``times`` (P,): linear in time, per wavelength."""
    order = np.argsort(white_times)
    wt, wr = np.asarray(white_times, float)[order], np.asarray(white_radiance, float)[order]
    t = np.asarray(times, float)
    return np.stack([np.interp(t, wt, wr[:, k]) for k in range(wr.shape[1])], axis=-1)


def radiance_to_brdf(radiance, white_radiance, white_reflectance, white_theta_i,
                     theta_i) -> np.ndarray:
    """Spectral BRDF f (..., K) sr⁻¹ from sample and white radiances (..., K).

    Parameters
    ----------
    radiance : (..., K) sample radiance, ``L = E f cos θi``
    white_radiance : (..., K) white radiance under the same lamp, ``L_w = E ρ_w cos θi_w / π``
    white_reflectance : (K,) ρ_w; white_theta_i : radians; theta_i : (...) radians
    """
    ratio = np.asarray(radiance, float) / np.where(white_radiance > 0, white_radiance, np.inf)
    scale = np.cos(white_theta_i) / (np.pi * np.cos(np.asarray(theta_i, float)))
    return ratio * np.asarray(white_reflectance, float) * np.asarray(scale)[..., None]


def _readings(journal: Journal, store: ImageStore):
    """(wavelengths, poses, times, spectra) of sample readings and (times, spectra) of white."""
    rows = [(s.pose, s.timestamp, store.get(s.images[0], mmap=False))
            for s in journal.samples() if s.images]
    if not rows:
        raise RigError(f"{journal.run_dir}: no spectra in the journal (not a spectroradiometer "
                       "run, or nothing measured yet)")
    nm = rows[0][2][:, 0]
    if any(r[2].shape != rows[0][2].shape or np.any(r[2][:, 0] != nm) for r in rows):
        raise RigError(f"{journal.run_dir}: spectra on different wavelength grids")
    pose = np.array([r[0] for r in rows])
    t = np.array([r[1] for r in rows])
    spectra = np.stack([r[2][:, 1] for r in rows])
    white = pose < 0
    return nm, pose[~white], t[~white], spectra[~white], t[white], spectra[white]


def spectral_samples(journal: Journal, plan: Plan, white_reflectance=None) -> SpectralSamples:
    """Drift-corrected spectral BRDF per pose of a complete run (see module docstring)."""
    nm, pose, t, spectra, wt, wspectra = _readings(journal, ImageStore(journal.run_dir))
    if len(wt) == 0:
        raise RigError("no white-reference reading: cannot calibrate")
    missing = sorted(set(range(plan.n_poses)) - set(pose.tolist()))
    if missing:
        raise RigError(f"run incomplete: poses {missing[:10]} ({len(missing)}) not measured; "
                       "resume it first")
    order = np.argsort(pose)                     # one reading per pose (the journal's key)
    rho = _white_reflectance(white_reflectance, nm)
    f = radiance_to_brdf(spectra[order], white_at(t[order], wt, wspectra), rho,
                         plan.white_angles[0], plan.angles[:, 0])
    drift = np.ptp(wspectra.sum(axis=1)) / np.mean(wspectra.sum(axis=1))
    prov = {"instrument": "spectroradiometer", "n_white_readings": int(len(wt)),
            "white_drift_peak_to_peak": float(drift), "units": "sr^-1"}
    return SpectralSamples(nm, f, plan.angles, t[order], wspectra, wt, prov)


def reduce_spectro_run(run_dir, bands=None, *, white_reflectance=None,
                       name: str = "") -> tuple[spectral.MeasuredBRDF, SpectralSamples]:
    """Material (N-band, through VMSC) and spectral samples of a spectroradiometer run.

    Parameters
    ----------
    run_dir : run directory or its journal file
    bands : spectral.BandModel the material is written in (virtual camera H_v; default the
        one recorded in the journal, else ``BandModel.default()``)
    white_reflectance : (K,) ρ_w on the instrument's grid (default: the Spectralon data)
    """
    from spectral.brdf.grid import AngleGrid as SpectralGrid

    run_dir = find_journal(run_dir)
    with Journal(run_dir) as journal:
        plan = Plan.from_dict(journal.meta("plan"))
        H, wl, centers = _band_arrays(bands, journal.meta("bands"))
        samples = spectral_samples(journal, plan, white_reflectance)
        f_cos = spectral.wavelengths.resample(samples.wavelengths, samples.brdf
                                              * np.cos(samples.angles[:, :1]), wl)
        table, n_filled = _fill_nearest(plan, spectral.vmsc.spectra_to_bands(H, f_cos))
        provenance = _provenance(journal, plan, samples.provenance, n_filled)
    provenance.update(instrument="spectroradiometer", spectral_samples=f"/{GROUP}",
                      vmsc="c = H (f cos θi): spectral.vmsc.spectra_to_bands of the "
                           "spectral samples resampled to the band grid")
    material = spectral.MeasuredBRDF(
        signals=table.astype(np.float32), grid=SpectralGrid(plan.grid.kind, dict(plan.grid.nodes)),
        band_wavelengths=wl, H=H, band_centers_nm=centers, calibration_scale=1.0,
        isotropic=plan.grid.kind == "isotropic3d", reciprocal=plan.reciprocal,
        provenance=provenance, name=name or str(provenance.get("sample", "measured")))
    return material, samples


def write_spectral_samples(path, samples: SpectralSamples) -> None:
    """Add (or replace) the ``/spectral_samples`` group of the material file ``path``
    (in place; :func:`save_spectro_material` writes it atomically with the material)."""
    import h5py

    with h5py.File(path, "a") as f:
        spectral_samples_group(f, samples)


def spectral_samples_group(f, samples: SpectralSamples) -> None:
    """Write (or replace) the ``/spectral_samples`` group into the open h5py file ``f``."""
    if GROUP in f:
        del f[GROUP]
    g = f.create_group(GROUP)
    g.attrs["units"] = "sr^-1"
    g.attrs["axes"] = "pose,wavelength"
    g.attrs["provenance"] = json.dumps(samples.provenance, sort_keys=True, default=str)
    for key in ("wavelengths", "brdf", "angles", "times", "white_radiance", "white_times"):
        g.create_dataset(key, data=np.asarray(getattr(samples, key), float))


def read_spectral_samples(path) -> SpectralSamples:
    """The spectral samples of a material file written by a spectroradiometer run."""
    import h5py

    with h5py.File(path, "r") as f:
        if GROUP not in f:
            raise RigError(f"{path}: no /{GROUP} group (not measured with a spectroradiometer)")
        g = f[GROUP]
        arrays = {k: g[k][()] for k in ("wavelengths", "brdf", "angles", "times",
                                        "white_radiance", "white_times")}
        return SpectralSamples(**arrays, provenance=json.loads(g.attrs["provenance"]))


def save_spectro_material(run_dir, out, **kwargs) -> spectral.MeasuredBRDF:
    """Reduce ``run_dir`` and write the material with its spectral samples to ``out``."""
    from spectral.brdf.io import write_brdf

    material, samples = reduce_spectro_run(run_dir, **kwargs)
    # one atomic file: the samples are never appended to a material already in place
    write_brdf(out, material.validate(), extra=lambda f: spectral_samples_group(f, samples))
    return material
