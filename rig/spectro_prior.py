"""Sample priors from the spectroradiometer: a few poses of a sample, stored in its material file.

The plan (:func:`prior_plan`) reads the sample at :data:`PRIOR_POSES_DEG`: two diffuse poses
(the 45°/0° colorimetric geometry and an off-specular 15°/60°), where the radiance factor is
the body colour, and two specular poses (45° and 15°), where a dielectric adds its
near-neutral surface reflection. Together they span what the material's band signals come
from, which is what its estimation matrix G needs to know (:mod:`spectral.estimation.
sample_prior`). Four readings take well under a minute; no camera is involved, so the
camera run and the prior run can happen in either order.

:func:`sample_prior` turns the reduced spectral samples (:mod:`rig.spectro_reduce`) into a
:class:`SamplePrior` (radiance factor β = π f and its reading variance);
:func:`attach_sample_prior` writes it into a material file as ``/sample_prior``.
"""

from __future__ import annotations

import numpy as np

from rig.errors import RigError
from rig.journal import Journal, find_journal
from rig.plan import Plan, make_grid
from rig.spectro_reduce import spectral_samples
from rig.spectroradiometer import spectro_plan
from spectral.estimation.sample_prior import DEFAULT_MIX, SamplePrior

#: (label, θi, θo, |φo − φi|) of the prior poses, degrees
PRIOR_POSES_DEG = (("diffuse 45/0", 45.0, 0.0, 0.0), ("diffuse 15/60", 15.0, 60.0, 0.0),
                   ("specular 45", 45.0, 45.0, 180.0), ("specular 15", 15.0, 15.0, 180.0))
#: relative standard deviation of one reading (PR-655 repeatability class; its simulator)
READING_NOISE = 0.003


def prior_grid_and_mask():
    """(isotropic AngleGrid, bool mask of the prior poses' cells)."""
    poses = np.array([p[1:] for p in PRIOR_POSES_DEG])
    thetas = sorted(set(poses[:, 0]) | set(poses[:, 1]))
    grid = make_grid(theta_nodes_deg=thetas, phi_nodes_deg=sorted(set(poses[:, 2])),
                     isotropic=True)
    ti, _, to, dphi = (np.degrees(a) for a in grid.cell_angles())
    mask = np.zeros(grid.shape, bool)
    for t_i, t_o, dp in poses:
        mask |= np.isclose(ti, t_i) & np.isclose(to, t_o) & np.isclose(dphi, dp)
    return grid, mask


def prior_plan(timing=None, **build_kwargs) -> Plan:
    """Ordered spectroradiometer plan of the prior poses (not reciprocal: both diffuse
    poses are read)."""
    grid, mask = prior_grid_and_mask()
    plan = spectro_plan(grid, timing=timing, cell_mask=mask, reciprocal=False, **build_kwargs)
    if plan.n_poses != len(PRIOR_POSES_DEG):
        raise RigError(f"prior plan: {plan.n_poses} of {len(PRIOR_POSES_DEG)} poses reachable "
                       "with this rig geometry")
    return plan


def sample_prior(samples, relative_noise: float = READING_NOISE, generic: str = "ohta",
                 mix: float = DEFAULT_MIX) -> SamplePrior:
    """The :class:`SamplePrior` of reduced spectral samples (``rig.spectro_reduce``).

    β = π f per pose; the variance of a reading is (relative_noise × mean β over poses)².
    """
    beta = np.clip(np.pi * np.asarray(samples.brdf, float), 0.0, None)
    variance = (float(relative_noise) * beta.mean(axis=0)) ** 2
    return SamplePrior(np.asarray(samples.wavelengths, float), beta,
                       np.asarray(samples.angles, float), variance, generic, mix)


def attach_sample_prior(run_dir, material_path, **kwargs) -> SamplePrior:
    """Reduce a prior run and write its ``/sample_prior`` into ``material_path``.

    ``kwargs`` go to :func:`sample_prior` (relative_noise, generic, mix).
    """
    from spectral.brdf.sample_prior_io import write_sample_prior

    run_dir = find_journal(run_dir)
    with Journal(run_dir) as journal:
        plan = Plan.from_dict(journal.meta("plan"))
        samples = spectral_samples(journal, plan)
    prior = sample_prior(samples, **kwargs)
    write_sample_prior(material_path, prior, {"run": str(run_dir), **samples.provenance})
    return prior
