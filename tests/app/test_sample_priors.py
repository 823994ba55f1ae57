"""The ``sample`` prior in the application: the renderer's G built from the materials' own
spectra, cache invalidation with the material, a clear error without one, and the
per-material training/validation table under the booth illuminants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import spectral
from app.core.pipeline import Pipeline
from app.core.sample_priors import BOOTH_ILLUMINANTS, error_table, format_error_table, resolve_prior
from spectral.estimation.priors import reflectance_set
from spectral.estimation.sample_prior import SamplePrior, from_spectra

DEMO = Path(__file__).resolve().parents[2] / "resources" / "demo" / "demo_part.step"
SIZE = (48, 36)
#: the G of a sample prior reproduces the sample's own poses (noise-free, FL11)
OWN_POSES_DE00 = 0.1


def _with_prior(tmp_path, name, f) -> str:
    m = spectral.load_material("red-satin")
    m.sample_prior = from_spectra(np.stack([f, f + 0.04, f + 0.5]))
    path = tmp_path / f"{name}.h5"
    m.save(path)
    return str(path)


def test_the_renderer_G_uses_the_material_sample_prior_and_follows_the_material(tmp_path):
    red, green = (_with_prior(tmp_path, n, reflectance_set("pmc")[i]) for n, i in (("a", 1), ("b", 13)))
    p = Pipeline.from_file(DEMO, size=SIZE, material=red, prior="sample")
    frame = p.render()
    assert np.all(np.isfinite(frame.XYZ))
    G_red = p.G().copy()
    p.set_material(green)
    assert not np.allclose(p.G(), G_red)                 # a new material, a new sample prior
    p.set_wavelength_step(1.0)                            # the prior follows the render grid
    assert p.G().shape == (401, G_red.shape[1]) and np.all(np.isfinite(p.G()))
    p.set_prior("ohta")
    assert not np.allclose(p.G()[::5], G_red)


def test_sample_prior_without_any_material_prior_says_which_materials():
    with pytest.raises(ValueError, match="no material of the scene .*'red-satin'"):
        resolve_prior("sample", [spectral.load_material("red-satin")])
    assert resolve_prior("ohta", []) == "ohta"


def test_two_materials_share_the_union_of_their_poses(tmp_path):
    mats = [spectral.MeasuredBRDF.load(_with_prior(tmp_path, n, reflectance_set("pmc")[i]))
            for n, i in (("a", 1), ("b", 13))]
    prior = resolve_prior("sample", mats)
    assert isinstance(prior, SamplePrior) and prior.spectra.shape[0] == 6


def test_error_table_covers_every_booth_illuminant_for_each_estimator_and_prior(tmp_path):
    m = spectral.MeasuredBRDF.load(_with_prior(tmp_path, "a", reflectance_set("pmc")[5]))
    rows = error_table(m, m.H, estimators=("wiener", "colour_fit"), priors=("ohta", "sample"))
    assert len(rows) == 2 * 2 * len(BOOTH_ILLUMINANTS)
    own = [r for r in rows if r["prior"] == "sample" and r["illuminant"] == "FL11"]
    assert all(r["train_max"] <= OWN_POSES_DE00 for r in own)
    assert all(np.isfinite(r["val_mean"]) for r in rows)
    text = format_error_table(rows)
    assert "FL11" in text and text.count("\n") == len(rows)


def test_error_table_leaves_out_the_sample_prior_of_a_material_without_one():
    m = spectral.load_material("red-satin")
    rows = error_table(m, m.H, priors=("ohta", "sample"), illuminants=("D65",))
    assert [r["prior"] for r in rows] == ["ohta"]
