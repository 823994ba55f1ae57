"""The bundled material library: names, loading, fidelity to the generator."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

import resources
from spectral.brdf.analytic import AnisotropicSatin
from spectral.brdf.library import load_material, material_names, material_path
from spectral.brdf.materials import AnalyticMaterial, Material
from spectral.core.errors import SpectralError
from spectral.estimation.bands import BandModel
from spectral.render.shading import shade

EXPECTED = {"red-satin", "red-satin-5deg", "matte-paint", "glossy-plastic", "metal", "rgl-satin"}
MAX_FILE_MB = 5.0
#: float32 storage of the generated signals
STORE_RTOL = 1e-6


def _generator():
    path = resources.path("materials", "make_materials.py")
    spec = importlib.util.spec_from_file_location("make_materials", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, mod)  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_names_and_sizes():
    names = material_names()
    assert EXPECTED <= set(names) and names == sorted(names)
    for n in names:
        assert material_path(n).stat().st_size < MAX_FILE_MB * 1e6


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_loads_and_is_a_material(name):
    brdf = load_material(name)
    assert isinstance(brdf, Material) and brdf.n_bands == 16
    albedo = brdf.albedo_estimate(0.3)
    assert np.all(albedo > 0) and np.all(albedo < 1)


def test_load_by_path(tmp_path):
    path = material_path("matte-paint")
    assert load_material(str(path)).grid == load_material("matte-paint").grid


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(SpectralError, match="red-satin"):
        load_material("no-such-material")
    with pytest.raises(SpectralError):
        load_material("missing.h5")


def test_red_satin_table_matches_the_analytic_model_at_nodes():
    brdf = load_material("red-satin")
    nodes = brdf.grid.nodes()
    expected = AnalyticMaterial(AnisotropicSatin(), BandModel.default()).evaluate(*nodes)
    np.testing.assert_allclose(brdf.signals, expected, rtol=STORE_RTOL, atol=1e-9)
    assert not brdf.isotropic and brdf.grid.kind == "full4d" and brdf.grid.shape == (5, 18, 5, 18)


def test_red_satin_is_red():
    brdf = load_material("red-satin-5deg")
    rho = brdf.albedo_estimate(0.2)
    centers = brdf.band_centers_nm
    assert rho[centers >= 640].min() > 4 * rho[centers <= 560].max()


def test_generator_is_deterministic(tmp_path):
    gen = _generator()
    gen.main(["matte-paint", "--out", str(tmp_path)])
    fresh = load_material(tmp_path / "matte-paint.h5")
    np.testing.assert_array_equal(fresh.signals, load_material("matte-paint").signals)


def test_measured_material_shades():
    brdf = load_material("glossy-plastic")
    H, W = 3, 4
    theta = np.full((1, H, W), 0.4, np.float32)
    out = shade(theta, np.zeros_like(theta), np.full((H, W), 0.4, np.float32),
                np.full((H, W), np.pi, np.float32), np.ones_like(theta), np.ones_like(theta),
                np.zeros((H, W), np.int32), np.ones((H, W), bool), [brdf], ("D65",))["D65"]
    np.testing.assert_allclose(out[0, 0], brdf.evaluate(0.4, 0.0, 0.4, np.pi), rtol=1e-5)


def test_rgl_satin_is_the_imported_measurement(data_dir):
    from spectral.brdf.importers.rgb_source import file_digest

    brdf = load_material("rgl-satin")
    source = data_dir / "brdf" / "satin_rosaline_rgb.bsdf"
    assert brdf.provenance["source_sha256"] == file_digest(source)
    assert brdf.isotropic and brdf.grid.kind == "isotropic3d"
