"""Environment map readers: OpenEXR RGB and Radiance RGBE, and their checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from spectral import SpectralError
from spectral.io import environment_maps as em
from spectral.io.environment_maps import (
    float_to_rgbe,
    read_environment,
    read_rgbe,
    rgbe_to_float,
    write_exr_rgb,
    write_rgbe,
)
from spectral.io.images import write_spectral_exr

#: RGBE keeps 8 mantissa bits of the largest channel: error ≤ 2^-8 of it (plus the ½ offset)
RGBE_RTOL = 2.0 ** -7
RNG = np.random.default_rng(3)


def _map(h=4, scale=10.0) -> np.ndarray:
    return (RNG.random((h, 2 * h, 3)) * scale).astype(np.float32)


@settings(max_examples=40, deadline=None)
@given(h=st.sampled_from([1, 4, 8, 40]), rle=st.booleans(),
       data=st.data())
def test_rgbe_round_trip(tmp_path_factory, h, rle, data):
    rgb = data.draw(hnp.arrays(np.float64, (h, 2 * h, 3),
                               elements=st.floats(1e-3, 1e4, allow_nan=False)))
    path = write_rgbe(tmp_path_factory.mktemp("rgbe") / "m.hdr", rgb, rle=rle)
    got = read_rgbe(path)
    assert got.shape == rgb.shape and got.dtype == np.float32
    peak = rgb.max(axis=-1, keepdims=True)
    assert np.all(np.abs(got - rgb) <= RGBE_RTOL * peak)


def test_rgbe_known_values():
    assert rgbe_to_float(np.array([128, 64, 0, 129], np.uint8)).tolist() == pytest.approx(
        [(128.5) / 128, 64.5 / 128, 0.5 / 128])
    assert rgbe_to_float(np.array([9, 9, 9, 0], np.uint8)).tolist() == [0.0, 0.0, 0.0]
    assert float_to_rgbe(np.array([1.0, 0.5, 0.0])).tolist() == [128, 64, 0, 129]


def test_exr_round_trip_and_separate_channels(tmp_path):
    import OpenEXR

    rgb = _map()
    np.testing.assert_array_equal(read_environment(write_exr_rgb(tmp_path / "m.exr", rgb)), rgb)
    with OpenEXR.File({"type": OpenEXR.scanlineimage},
                      {c: np.ascontiguousarray(rgb[..., i]) for i, c in enumerate("RGB")}) as f:
        f.write(str(tmp_path / "sep.exr"))
    np.testing.assert_array_equal(read_environment(tmp_path / "sep.exr"), rgb)


def test_bundled_studio_reads():
    from resources import path

    rgb = read_environment(path("environments", "studio.exr"))
    assert rgb.shape == (512, 1024, 3) and rgb.min() > 0


@pytest.mark.parametrize("bad, match", [
    (np.ones((4, 4, 3), np.float32), "width = 2"),
    (np.full((4, 8, 3), np.nan, np.float32), "non-finite"),
    (-np.ones((4, 8, 3), np.float32), "negative"),
])
def test_bad_exr_maps_are_refused(tmp_path, bad, match):
    import OpenEXR  # written raw: our own writer refuses non-finite images

    path = tmp_path / "bad.exr"
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      {"RGB": np.ascontiguousarray(bad)}) as f:
        f.write(str(path))
    with pytest.raises(SpectralError, match=match):
        read_environment(path)


def test_size_limit_is_checked_from_the_header(tmp_path, monkeypatch):
    path = write_rgbe(tmp_path / "m.hdr", _map(8))
    monkeypatch.setattr(em, "MAX_PIXELS", 100)
    with pytest.raises(SpectralError, match="more than 100"):
        read_environment(path)


def test_bad_files_are_refused(tmp_path):
    with pytest.raises(SpectralError, match="environment maps are"):
        read_environment(tmp_path / "m.png")
    with pytest.raises(SpectralError, match="no such file"):
        read_environment(tmp_path / "none.hdr")
    (tmp_path / "junk.hdr").write_bytes(b"P6 not radiance")
    with pytest.raises(SpectralError, match="not a Radiance"):
        read_environment(tmp_path / "junk.hdr")
    good = write_rgbe(tmp_path / "m.hdr", _map(8)).read_bytes()
    (tmp_path / "short.hdr").write_bytes(good[:-10])
    with pytest.raises(SpectralError, match="ends early"):
        read_environment(tmp_path / "short.hdr")
    (tmp_path / "flip.hdr").write_bytes(good.replace(b"-Y 8 +X 16", b"+Y 8 +X 16"))
    with pytest.raises(SpectralError, match="resolution"):
        read_environment(tmp_path / "flip.hdr")
    (tmp_path / "junk.exr").write_bytes(b"not an exr")
    with pytest.raises(SpectralError, match="OpenEXR"):
        read_environment(tmp_path / "junk.exr")


def test_spectral_exr_is_refused_with_a_reason(tmp_path):
    path = write_spectral_exr(tmp_path / "s.exr", np.ones((4, 8, 2), np.float32), [500.0, 600.0])
    with pytest.raises(SpectralError, match="spectral EXR"):
        read_environment(path)
