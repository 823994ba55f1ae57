"""``spectracad sample-prior``: poses, a simulated prior run into the material file, the
error table, and the unknown-estimator message."""

from __future__ import annotations

import shutil

import pytest

import spectral
from app.cli import main
from spectral.brdf.library import LIBRARY_DIR


@pytest.fixture
def material(tmp_path):
    path = tmp_path / "m.h5"
    shutil.copy(LIBRARY_DIR / "glossy-plastic.h5", path)
    return path


def test_poses_are_listed(material, capsys):
    assert main(["sample-prior", str(material), "--poses"]) == 0
    out = capsys.readouterr().out
    assert out.count("specular") == 2 and out.count("diffuse") == 2


def test_a_simulated_run_writes_the_prior_and_the_table_shows_it(material, capsys):
    assert main(["sample-prior", str(material), "--simulate", "--sample", "plastic"]) == 0
    assert spectral.MeasuredBRDF.load(material).sample_prior.spectra.shape[0] == 4
    assert main(["sample-prior", str(material), "--errors", "--estimator", "wiener",
                 "--prior", "sample"]) == 0
    out = capsys.readouterr().out
    for ill in ("D65", "A", "FL2", "FL11", "FL12", "LED-B1"):
        assert f"wiener      sample        {ill}" in out


def test_an_unknown_estimator_names_the_known_ones(material):
    with pytest.raises(SystemExit, match="known: wiener"):
        main(["sample-prior", str(material), "--errors", "--estimator", "magic"])
