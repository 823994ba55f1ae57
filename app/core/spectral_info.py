"""What the spectral panel shows, computed without Qt: SPD, estimation and band matrices,
training error, all on the render's wavelength grid.

The GUI runs :func:`spectral_info` in its render worker and only plots the result.
"""

from __future__ import annotations

import spectral
from app.core import sample_priors, stages
from app.core.memo import Memo

#: training set of the error figure when the prior is not one named reflectance set
DEFAULT_TRAINING_SET = "ohta"


def training_set(prior: str) -> str:
    """The reflectance set the training error is computed on for ``prior``.

    The prior itself when it is one of ``spectral.PRIORS`` (a single named set), else
    :data:`DEFAULT_TRAINING_SET` (combined priors ``"a:b"`` and analytic ones).

    >>> training_set("not-a-set")
    'ohta'
    """
    if prior in spectral.PRIORS and ":" not in prior:
        return prior
    return DEFAULT_TRAINING_SET


def spectral_info(settings, memo=None) -> dict:
    """The spectral panel's data for ``settings`` (an :class:`app.core.settings.RenderSettings`).

    Returns
    -------
    dict
        ``wavelengths`` (M,) nm, the grid the render uses (``settings.wavelength_step``);
        ``spd`` (M,) the illuminant; ``G`` (M, N) the estimation matrix; ``H`` (N, M) the
        band matrix of the material on that grid; ``centers_nm`` (N,) band centres;
        ``training_set`` and ``training_error`` (``spectral.training_error``'s dict, ΔE00
        of the reflectances of that set, or of the sample's poses for the ``sample`` prior,
        through H and G under the illuminant); ``booth_errors``, training and validation
        ΔE00 under each booth illuminant (:func:`app.core.sample_priors.error_table`); and
        the ``illuminant``, ``prior`` and ``estimator`` names.

    ``memo``: an :class:`app.core.memo.Memo` to keep the material, G and H in (the render
    pipeline's, so the panel and the render share them), or None to compute afresh.
    """
    memo = memo or Memo()
    s, step = settings, float(settings.wavelength_step)
    wl = memo.get("grid", step, lambda: stages.wavelength_grid(step))
    material = memo.get("material", s.material, lambda: stages.material(s.material))
    H = memo.get("H", step, lambda: stages.band_matrix(material, wl), owner=material)
    G = memo.get("G", (s.estimator, str(s.prior), str(s.noise), step),
                 lambda: stages.estimation_matrix(material, s.estimator, s.prior, s.noise, wl),
                 owner=material)
    spd = spectral.illuminant(settings.illuminant, wl)
    training, spectra = sample_priors.training_of(settings.prior, material, wl, training_set)
    error = spectral.training_error(G, H, spectra, spd, wl)
    booth = sample_priors.error_table(material, H, (s.estimator,), (s.prior,),
                                      noise=stages.noise_argument(s.noise), wavelengths=wl)
    return {"wavelengths": wl, "spd": spd, "illuminant": settings.illuminant, "G": G,
            "H": H, "centers_nm": material.band_centers_nm, "training_set": training,
            "training_error": error, "prior": settings.prior, "estimator": settings.estimator,
            "booth_errors": booth}
