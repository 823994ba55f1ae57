"""Sample priors in the application: the ``sample`` prior and the per-material error table.

The renderer has one G per frame (relighting folds it into a 3 × N matrix per light group),
so the ``sample`` prior of a scene is the union of its materials' sample priors: the poses
of every material that carries one (``MeasuredBRDF.sample_prior``). A single measured
material in the scene gets exactly its own prior.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import spectral
from spectral.estimation.priors import SAMPLE_PRIOR
from spectral.estimation.sample_prior import union
from spectral.estimation.wiener import estimate_error

#: the booth illuminants the error table reports (the issue's set: FL11 = F11)
BOOTH_ILLUMINANTS = ("D65", "A", "FL2", "FL11", "FL12", "LED-B1")


def scene_sample_prior(materials):
    """The union of the sample priors of ``materials`` (ValueError when none has one)."""
    priors = [m.sample_prior for m in materials if getattr(m, "sample_prior", None) is not None]
    if not priors:
        names = ", ".join(repr(getattr(m, "name", "?")) for m in materials)
        raise ValueError(f"prior 'sample': no material of the scene ({names}) carries a sample "
                         "prior (the /sample_prior group written by `spectracad sample-prior`)")
    return priors[0] if len(priors) == 1 else union(priors)


def resolve_prior(prior, materials):
    """The ``prior`` argument of :func:`spectral.estimation_matrix`: a name, or a
    :class:`SamplePrior` for ``sample``."""
    return scene_sample_prior(materials) if str(prior) == SAMPLE_PRIOR else str(prior)


def sample_prior_owners(prior, materials) -> tuple:
    """Cache-key part naming the materials a ``sample`` prior depends on (empty otherwise)."""
    if str(prior) != SAMPLE_PRIOR:
        return ()
    return tuple((getattr(m, "name", ""), id(m)) for m in materials)


def error_table(material, H, estimators=("wiener",), priors=("ohta", SAMPLE_PRIOR), noise=None,
                validation: str = "pmc", illuminants=BOOTH_ILLUMINANTS,
                wavelengths=spectral.WAVELENGTHS) -> list[dict]:
    """Training and validation ΔE00 of G per (estimator, prior) under each booth illuminant.

    ``H`` (N, M): the material's band matrix on ``wavelengths`` (:func:`app.core.stages.band_matrix`).

    Training: noise-free signals of the prior's own spectra (the sample's poses for
    ``sample``, the reflectance set otherwise). Validation: spectra the G was not built
    from: the reflectance set ``validation`` for a generic prior; for ``sample``, each pose
    estimated by the G of the other poses (leave one pose out; needs two poses). Rows for a
    ``sample`` prior of a material without one are left out.

    Returns
    -------
    list of dict(estimator, prior, illuminant, train_mean, train_max, val_mean, val_max)
    """
    wl, H = np.asarray(wavelengths, float), np.asarray(H, float)
    noise = float(np.mean(spectral.BandModel.default().noise.variance(0.5))) if noise is None \
        else noise
    rows = []
    for prior in priors:
        if str(prior) == SAMPLE_PRIOR and getattr(material, "sample_prior", None) is None:
            continue
        resolved = resolve_prior(prior, [material])
        for est in estimators:
            G = spectral.estimation_matrix(est, H, prior=resolved, noise=noise, wavelengths=wl)
            train = _training_spectra(resolved, wl)
            val, val_hat = _validation(est, H, resolved, noise, wl, validation, G)
            for ill in illuminants:
                spd = spectral.illuminant(ill, wl)
                t = estimate_error(train, train @ H.T @ G.T, spd, wl)
                v = estimate_error(val, val_hat, spd, wl)
                rows.append({"estimator": est, "prior": str(prior), "illuminant": ill,
                             "train_mean": t["mean_dE00"], "train_max": t["max_dE00"],
                             "val_mean": v["mean_dE00"], "val_max": v["max_dE00"]})
    return rows


def _validation(est, H, prior, noise, wl, validation, G):
    """(validation spectra (V, M), their noise-free estimates (V, M))."""
    from spectral.estimation.priors import reflectance_set
    from spectral.estimation.sample_prior import SamplePrior

    if not isinstance(prior, SamplePrior):
        F = reflectance_set(validation, wl)
        return F, F @ H.T @ G.T
    F = _training_spectra(prior, wl)
    if F.shape[0] < 2:
        return F, F @ H.T @ G.T
    out = []
    for p in range(F.shape[0]):
        keep = np.arange(F.shape[0]) != p
        rest = dataclasses.replace(prior, spectra=prior.spectra[keep], angles=prior.angles[keep])
        G_p = spectral.estimation_matrix(est, H, prior=rest, noise=noise, wavelengths=wl)
        out.append(G_p @ (H @ F[p]))
    return F, np.stack(out)


def training_of(prior, material, wavelengths, named_set) -> tuple[str, object]:
    """(label, training reflectances or set name) of the panel's training error:
    the sample's poses for ``sample``, else ``named_set(prior)``."""
    if str(prior) == SAMPLE_PRIOR:
        return "sample poses", _training_spectra(resolve_prior(prior, [material]), wavelengths)
    name = named_set(str(prior))
    return name, name


def _training_spectra(prior, wavelengths) -> np.ndarray:
    from spectral.estimation.priors import reflectance_set
    from spectral.estimation.sample_prior import SamplePrior, pose_spectra

    if isinstance(prior, SamplePrior):
        return pose_spectra(prior, wavelengths)
    if prior.startswith("markov:"):
        return reflectance_set("ohta", wavelengths)
    return reflectance_set(prior, wavelengths)


def format_error_table(rows: list[dict]) -> str:
    """The table as text: one line per (estimator, prior, illuminant)."""
    head = f"{'estimator':<12}{'prior':<14}{'illuminant':<11}{'train mean/max':>16}{'val mean/max':>16}"
    lines = [head] + [
        f"{r['estimator']:<12}{r['prior']:<14}{r['illuminant']:<11}"
        f"{r['train_mean']:9.3f}/{r['train_max']:6.3f}{r['val_mean']:9.3f}/{r['val_max']:6.3f}"
        for r in rows]
    return "\n".join(lines)
