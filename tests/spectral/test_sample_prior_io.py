"""The /sample_prior group of a material file: round trip through MeasuredBRDF, files
without it, in-place attach, damaged groups refused by file and field (hypothesis reader test)."""

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import spectral
from spectral import SpectralError
from spectral.brdf.sample_prior_io import read_sample_prior, write_sample_prior
from spectral.estimation.sample_prior import from_spectra

WL_INSTRUMENT = np.arange(380.0, 781.0, 4.0)


def _material(tmp_path, name="m.h5", prior=None):
    m = spectral.load_material("red-satin")
    m.sample_prior = prior
    path = tmp_path / name
    m.save(path)
    return path


def _prior(seed=0, poses=3):
    rng = np.random.default_rng(seed)
    return from_spectra(rng.uniform(0, 1.5, (poses, WL_INSTRUMENT.size)), WL_INSTRUMENT,
                        angles=rng.uniform(0, 1.5, (poses, 4)),
                        variance=rng.uniform(0, 1e-5, WL_INSTRUMENT.size), mix=0.01)


def _same(a, b):
    for key in ("wavelengths", "spectra", "angles", "variance"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert (a.generic, a.mix) == (b.generic, b.mix)


def test_round_trip_through_the_material_file(tmp_path):
    prior = _prior()
    back = spectral.MeasuredBRDF.load(_material(tmp_path, prior=prior)).sample_prior
    _same(back, prior)


def test_a_material_without_the_group_has_no_sample_prior(tmp_path):
    path = _material(tmp_path)
    assert spectral.MeasuredBRDF.load(path).sample_prior is None
    assert read_sample_prior(path) is None


def test_attach_in_place_keeps_the_table_and_replaces_an_older_prior(tmp_path):
    path = _material(tmp_path)
    before = spectral.MeasuredBRDF.load(path).signals
    write_sample_prior(path, _prior(1))
    write_sample_prior(path, _prior(2, poses=4), {"run": "x"})
    m = spectral.MeasuredBRDF.load(path)
    np.testing.assert_array_equal(m.signals, before)
    _same(m.sample_prior, _prior(2, poses=4))


@pytest.mark.parametrize("field, data, match", [
    ("spectra", np.ones((2, 7)), r"/sample_prior: .*spectra must be"),
    ("variance", -np.ones(WL_INSTRUMENT.size), r"/sample_prior: .*variance must be"),
    ("angles", np.ones((9, 4)), r"/sample_prior: .*angles must be"),
])
def test_a_damaged_group_is_refused_naming_file_and_field(tmp_path, field, data, match):
    path = _material(tmp_path, prior=_prior())
    with h5py.File(path, "a") as f:
        del f["sample_prior"][field]
        f["sample_prior"].create_dataset(field, data=data)
    with pytest.raises(SpectralError, match=match) as exc:
        spectral.MeasuredBRDF.load(path)
    assert str(path) in str(exc.value)


def test_a_non_group_sample_prior_is_refused(tmp_path):
    path = _material(tmp_path)
    with h5py.File(path, "a") as f:
        f.create_dataset("sample_prior", data=np.zeros(3))
    with pytest.raises(SpectralError, match="expected a group"):
        spectral.MeasuredBRDF.load(path)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 4), st.just(WL_INSTRUMENT.size)),
                  elements=st.floats(-1.0, 1e4) | st.just(np.nan)),
       st.floats(-0.5, 1.5) | st.just(np.nan))
def test_reader_accepts_valid_groups_and_refuses_invalid_ones_with_a_spectral_error(
        tmp_path, spectra, mix):
    path = _material(tmp_path, "h.h5")
    with h5py.File(path, "a") as f:
        if "sample_prior" in f:
            del f["sample_prior"]
        g = f.create_group("sample_prior")
        g.create_dataset("wavelengths", data=WL_INSTRUMENT)
        g.create_dataset("spectra", data=spectra)
        g.create_dataset("angles", data=np.zeros((spectra.shape[0], 4)))
        g.create_dataset("variance", data=np.zeros(WL_INSTRUMENT.size))
        g.attrs["generic"] = "ohta"
        g.attrs["mix"] = mix
    valid = (np.all(np.isfinite(spectra)) and spectra.min() >= 0 and spectra.max() <= 1e3
             and np.isfinite(mix) and 0 <= mix <= 1)
    if valid:
        np.testing.assert_array_equal(read_sample_prior(path).spectra, spectra)
    else:
        with pytest.raises(SpectralError, match=str(path)):
            read_sample_prior(path)
