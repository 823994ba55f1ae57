"""Image writers: exact round trips and clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.core.errors import SpectralError
from spectral.io.images import (
    exr_channel_name,
    read_band_tiff,
    read_png,
    read_rgb16_png,
    read_signals_tiff,
    read_spectral_exr,
    write_band_tiff,
    write_png,
    write_rgb16_png,
    write_signals_tiff,
    write_spectral_exr,
)

RNG = np.random.default_rng(7)


def test_png_round_trip(tmp_path):
    rgb = RNG.integers(0, 256, (9, 11, 3), dtype=np.uint8)
    np.testing.assert_array_equal(read_png(write_png(tmp_path / "a.png", rgb)), rgb)


def test_band_tiff_round_trip_keeps_centres(tmp_path):
    bands = RNG.random((6, 5, 16)).astype(np.float32) * 3.0
    centers = np.arange(400.0, 701.0, 20.0)
    got, c = read_band_tiff(write_band_tiff(tmp_path / "b.tiff", bands, centers))
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, bands)
    np.testing.assert_array_equal(c, centers)


def test_tifffile_sees_float32_with_n_samples(tmp_path):
    import tifffile

    write_band_tiff(tmp_path / "b.tiff", np.zeros((3, 4, 5), np.float32), [1, 2, 3, 4, 5])
    with tifffile.TiffFile(tmp_path / "b.tiff") as tif:
        page = tif.pages[0]
        assert page.samplesperpixel == 5 and page.dtype == np.float32


def test_spectral_exr_round_trip(tmp_path):
    wl = np.arange(380.0, 781.0, 5.0)
    v = RNG.random((4, 6, wl.size)).astype(np.float32)
    got, w = read_spectral_exr(write_spectral_exr(tmp_path / "s.exr", v, wl))
    np.testing.assert_array_equal(got, v)
    np.testing.assert_array_equal(w, wl)


def test_spectral_exr_layout(tmp_path):
    import OpenEXR

    write_spectral_exr(tmp_path / "s.exr", np.ones((2, 2, 2), np.float32), [550.0, 552.5])
    with OpenEXR.File(str(tmp_path / "s.exr")) as f:
        assert f.header()["spectralLayoutVersion"] == "1.0"
        assert set(f.channels()) == {"S0.550,000000nm", "S0.552,500000nm"}


def test_exr_channel_name():
    assert exr_channel_name(550) == "S0.550,000000nm"
    assert exr_channel_name(402.25) == "S0.402,250000nm"


def test_non_spectral_exr_rejected(tmp_path):
    import OpenEXR

    with OpenEXR.File({"type": OpenEXR.scanlineimage}, {"R": np.ones((2, 2), np.float32)}) as f:
        f.write(str(tmp_path / "rgb.exr"))
    with pytest.raises(SpectralError, match="spectral"):
        read_spectral_exr(tmp_path / "rgb.exr")
    (tmp_path / "junk.exr").write_bytes(b"not an exr")
    with pytest.raises(SpectralError):
        read_spectral_exr(tmp_path / "junk.exr")


def test_signals_tiff_16bit_round_trip(tmp_path):
    codes = RNG.integers(0, 65536, (5, 4, 6))
    got = read_signals_tiff(write_signals_tiff(tmp_path / "s.tiff", codes / 65535.0))
    np.testing.assert_array_equal(np.round(got * 65535).astype(int), codes)


def test_signals_are_clipped(tmp_path):
    sig = np.full((1, 1, 6), 2.0)
    sig[..., 0] = -1.0
    got = read_signals_tiff(write_signals_tiff(tmp_path / "s.tiff", sig))
    np.testing.assert_array_equal(got[0, 0], [0, 1, 1, 1, 1, 1])


def test_rgb16_png_round_trip_and_pillow_reads_it(tmp_path):
    from PIL import Image

    codes = RNG.integers(0, 65536, (7, 3, 3)).astype(np.uint16)
    path = write_rgb16_png(tmp_path / "x.png", codes / 65535.0)
    np.testing.assert_array_equal(read_rgb16_png(path), codes)
    with Image.open(path) as im:  # a valid PNG for other readers too
        assert im.size == (3, 7)
        im.load()


@pytest.mark.parametrize(
    "call",
    [
        lambda p: write_png(p / "a.png", np.zeros((2, 2, 3), np.float32)),
        lambda p: write_png(p / "a.png", np.zeros((2, 2), np.uint8)),
        lambda p: write_band_tiff(p / "a.tiff", np.zeros((2, 2, 3)), [1, 2]),
        lambda p: write_spectral_exr(p / "a.exr", np.zeros((2, 2, 3)), [1, 2]),
        lambda p: write_signals_tiff(p / "a.tiff", np.zeros((2, 2, 3))),
        lambda p: write_rgb16_png(p / "a.png", np.full((2, 2, 3), np.nan)),
    ],
)
def test_bad_input(tmp_path, call):
    with pytest.raises(SpectralError):
        call(tmp_path)


def test_plain_tiff_is_not_a_band_image(tmp_path):
    import tifffile

    tifffile.imwrite(tmp_path / "p.tiff", np.zeros((2, 2), np.uint8))
    with pytest.raises(SpectralError, match="centers_nm"):
        read_band_tiff(tmp_path / "p.tiff")


@pytest.mark.parametrize("writer", ["exr", "tiff", "rgb_exr"])
def test_non_finite_values_never_reach_a_file(tmp_path, writer):
    from spectral.core.errors import SpectralError
    from spectral.io.environment_maps import write_exr_rgb
    from spectral.io.images import write_band_tiff, write_spectral_exr

    img = np.ones((4, 5, 3), np.float32)
    img[1, 2, 0], img[3, 3, 2] = np.nan, np.inf
    out = tmp_path / f"out.{writer}"
    write = {"exr": lambda: write_spectral_exr(out, img, [450.0, 550.0, 650.0]),
             "tiff": lambda: write_band_tiff(out, img, [450.0, 550.0, 650.0]),
             "rgb_exr": lambda: write_exr_rgb(out, img)}[writer]
    with pytest.raises(SpectralError, match="2 NaN/inf values in 2 pixels"):
        write()
    assert not out.exists()
