"""The spectral panel shows the training / validation ΔE00 under each booth illuminant for
the chosen estimator and prior, and offers the ``sample`` prior and ``colour_fit``."""

from __future__ import annotations

import numpy as np
import pytest

import spectral
from app.core.sample_priors import BOOTH_ILLUMINANTS
from app.core.settings import RenderSettings
from app.core.spectral_info import spectral_info
from spectral.estimation.priors import reflectance_set
from spectral.estimation.sample_prior import from_spectra

pytestmark = pytest.mark.gui


@pytest.fixture
def sample_material(tmp_path):
    f = reflectance_set("pmc")[7]
    m = spectral.load_material("red-satin")
    m.sample_prior = from_spectra(np.stack([f, f + 0.04, f + 0.5]))
    m.save(tmp_path / "s.h5")
    return str(tmp_path / "s.h5")


def test_panel_offers_the_sample_prior_and_shows_booth_errors(qtbot, sample_material):
    from app.core.state import AppState
    from app.qt.qt_spectral_panel import QtSpectralPanel

    state = AppState()
    panel = QtSpectralPanel(state.spectral, lights=state.lights)
    qtbot.addWidget(panel)
    assert panel.prior.findText("sample") >= 0
    assert panel.estimator.findText("colour_fit") >= 0
    info = spectral_info(RenderSettings(material=sample_material, prior="sample"))
    assert info["training_set"] == "sample poses"
    panel.show_info(info)
    lines = panel.booth_label.text().splitlines()
    assert [line.split()[0] for line in lines] == list(BOOTH_ILLUMINANTS)
    assert "train 0.0" in lines[BOOTH_ILLUMINANTS.index("FL11")]      # its own poses: < 0.1
