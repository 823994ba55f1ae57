"""Light-group band images in the spectral EXR: exact round trip, relight identity, clear errors."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectral.core.errors import SpectralError
from spectral.io.exr_groups import DATA_ATTRIBUTE, VERSION_ATTRIBUTE, group_channel_name, group_layer
from spectral.io.images import read_spectral_exr, read_spectral_exr_groups, write_spectral_exr
from spectral.render.light_groups import LightGroupBands, SpectralGroups

#: float32 rounding of a float64 sum: the relight of the stored data against the S0 channels
RELIGHT_RTOL = 2 * np.finfo(np.float32).eps


def make_groups(names, h=3, w=4, n=5, m=9, seed=0) -> SpectralGroups:
    rng = np.random.default_rng(seed)
    wl = 400.0 + 10.0 * np.arange(m)
    groups = tuple(LightGroupBands(name, rng.random((h, w, n)).astype(np.float32), f"ill-{i}",
                                   0.2 + rng.random(m), float(rng.random()))
                   for i, name in enumerate(names))
    return SpectralGroups(groups, rng.normal(size=(m, n)), wl, 400.0 + 30.0 * np.arange(n), 1.7)


def write(path, sg: SpectralGroups) -> Path:
    return write_spectral_exr(path, sg.spectral_radiance(), sg.wavelengths, groups=sg)


def assert_same(got: SpectralGroups, sg: SpectralGroups) -> None:
    for field in ("G", "wavelengths", "band_centers_nm"):
        np.testing.assert_array_equal(getattr(got, field), getattr(sg, field))
    assert (got.exposure, got.observer) == (sg.exposure, sg.observer)
    assert [g.name for g in got.groups] == [g.name for g in sg.groups]
    for a, b in zip(got.groups, sg.groups, strict=True):
        assert a.bands.dtype == np.float32
        np.testing.assert_array_equal(a.bands, b.bands)
        np.testing.assert_array_equal(a.spd, b.spd)
        assert (a.illuminant, a.factor) == (b.illuminant, b.factor)


def test_round_trip_is_exact(tmp_path):
    sg = make_groups(["key", "env:R", "a.b"])
    assert_same(read_spectral_exr_groups(write(tmp_path / "g.exr", sg)), sg)


def test_layer_names_escape_every_byte_outside_the_safe_set():
    assert group_layer("key_1-a") == "group.key_1-a"
    assert group_layer("env:R") == "group.env%3AR"
    assert group_layer("a.b c%") == "group.a%2Eb%20c%25"
    assert group_layer("é") == "group.%C3%A9"
    assert group_channel_name("env:R", 3) == "group.env%3AR.band03"


def test_layout_channels_and_header(tmp_path):
    import OpenEXR

    sg = make_groups(["env:R", "fill"], n=3)
    with OpenEXR.File(str(write(tmp_path / "g.exr", sg))) as f:
        names, header = set(f.channels()), dict(f.header())
    assert {"group.env%3AR.band00", "group.env%3AR.band02", "group.fill.band01"} <= names
    assert sum(n.startswith("S0.") for n in names) == sg.wavelengths.size
    assert header["spectralLayoutVersion"] == "1.0" and header[VERSION_ATTRIBUTE] == "1.0"
    data = json.loads(header[DATA_ATTRIBUTE])
    assert set(data) == {"wavelengths_nm", "band_centers_nm", "G", "exposure", "observer", "ybar", "groups"}
    assert set(data["groups"][0]) == {"name", "layer", "illuminant", "spd", "factor", "k"}
    assert data["groups"][0]["layer"] == "group.env%3AR"


def test_relighting_the_stored_data_by_hand_reproduces_the_spectral_channels(tmp_path):
    """What docs/formats.md tells an outside tool to do, in plain numpy."""
    import OpenEXR

    path = write(tmp_path / "g.exr", make_groups(["key", "env:G"]))
    v, _ = read_spectral_exr(path)
    with OpenEXR.File(str(path)) as f:
        data = json.loads(f.header()[DATA_ATTRIBUTE])
        planes = {k: np.array(c.pixels) for k, c in f.channels().items()}
    G, wl, ybar = (np.array(data[k]) for k in ("G", "wavelengths_nm", "ybar"))
    out = 0.0
    for g in data["groups"]:
        c = np.stack([planes[f"{g['layer']}.band{i:02d}"] for i in range(G.shape[1])], -1)
        S = np.array(g["spd"])
        k = np.pi * data["exposure"] * 100 / ((wl[1] - wl[0]) * (S @ ybar))
        assert k == pytest.approx(g["k"], rel=1e-12)
        out = out + g["factor"] * g["k"] * S * (c.astype(np.float64) @ G.T)
    np.testing.assert_allclose(out, v, rtol=RELIGHT_RTOL, atol=RELIGHT_RTOL * np.abs(v).max())


NAMES = st.lists(st.text(min_size=1, max_size=12), min_size=1, max_size=3, unique=True)


# grids of at least 6 samples: colour-science does not interpolate the CMFs onto fewer
@settings(max_examples=40, deadline=None)
@given(NAMES, st.integers(1, 4), st.integers(1, 4), st.integers(1, 5), st.integers(6, 12),
       st.integers(0, 2**16))
def test_any_group_names_and_sizes_round_trip(names, h, w, n, m, seed):
    sg = make_groups(names, h, w, n, m, seed)
    with tempfile.TemporaryDirectory() as tmp:
        got = read_spectral_exr_groups(write(Path(tmp) / "g.exr", sg))
    assert_same(got, sg)


# ---------------------------------------------------------------------- bad input
def _rewrite(src: Path, dst: Path, *, header=None, channels=None) -> Path:
    """Copy an EXR with its header and channels edited (callables on the dicts)."""
    import OpenEXR

    with OpenEXR.File(str(src)) as f:
        h = {k: v for k, v in f.header().items() if k not in ("channels", "dataWindow", "displayWindow")}
        c = {k: np.array(v.pixels) for k, v in f.channels().items()}
    with OpenEXR.File(header(h) if header else h, channels(c) if channels else c) as f:
        f.write(str(dst))
    return dst


def _edit_data(edit):
    def header(h):
        data = json.loads(h[DATA_ATTRIBUTE])
        edit(data)
        return {**h, DATA_ATTRIBUTE: json.dumps(data)}
    return header


def _drop(d, key):
    d.pop(key)
    return d


BAD_HEADERS = {
    "no version": (lambda h: _drop(h, VERSION_ATTRIBUTE), "no 'spectracadGroupsVersion'"),
    "version 2": (lambda h: {**h, VERSION_ATTRIBUTE: "2.0"}, "expected '1.x', got '2.0'"),
    "no data": (lambda h: _drop(h, DATA_ATTRIBUTE), "expected a JSON string, got nothing"),
    "not JSON": (lambda h: {**h, DATA_ATTRIBUTE: "{G: 1"}, "not valid JSON"),
    "no G": (_edit_data(lambda d: d.pop("G")), "field 'G': missing"),
    "G ragged": (_edit_data(lambda d: d["G"][0].pop()),
                 "field 'G': expected a (9, n) array of numbers, got ragged"),
    "G of strings": (_edit_data(lambda d: d.update(G=[["1"] * len(r) for r in d["G"]])),
                     "field 'G': expected a"),
    "exposure a string": (_edit_data(lambda d: d.update(exposure="1")), "field 'exposure': expected float"),
    "exposure 0": (_edit_data(lambda d: d.update(exposure=0)), "exposure: expected a finite number > 0"),
    "other grid": (_edit_data(lambda d: d.update(wavelengths_nm=d["wavelengths_nm"][:-1])),
                   "field 'wavelengths_nm': expected the"),
    "spd short": (_edit_data(lambda d: d["groups"][1]["spd"].pop()), "field 'groups[1].spd'"),
    "no factor": (_edit_data(lambda d: d["groups"][0].pop("factor")), "field 'groups[0].factor': missing"),
    "wrong layer": (_edit_data(lambda d: d["groups"][0].update(layer="group.env:R")),
                    "field 'groups[0].layer': expected 'group.env%3AR'"),
    "wrong k": (_edit_data(lambda d: d["groups"][1].update(k=1.0)), "field 'groups[1].k': expected"),
    "wrong ybar": (_edit_data(lambda d: d.update(ybar=[0.5] * len(d["ybar"]))), "field 'ybar'"),
    "groups not a list": (_edit_data(lambda d: d.update(groups={})), "field 'groups': expected list"),
}


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("exr") / "good.exr", make_groups(["env:R", "fill"], n=3))


def _one_line_error(path: Path, match: str) -> None:
    with pytest.raises(SpectralError) as info:
        read_spectral_exr_groups(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path)) and match in message, message


@pytest.mark.parametrize("case", BAD_HEADERS, ids=str)
def test_bad_header_is_a_one_line_error(good, tmp_path, case):
    edit, match = BAD_HEADERS[case]
    _one_line_error(_rewrite(good, tmp_path / "bad.exr", header=edit), match)


@pytest.mark.parametrize("edit, match", [
    (lambda c: _drop(c, "group.fill.band02"), "channel 'group.fill.band02' missing"),
    (lambda c: {**c, "group.fill.band01": c["group.fill.band01"].astype(np.float16)},
     "channel 'group.fill.band01': expected a FLOAT (float32) plane, got float16"),
    (lambda c: {**c, "group.fill.band03": c["group.fill.band00"]}, "channel 'group.fill.band03'"),
], ids=["missing", "half", "extra"])
def test_bad_channel_is_a_one_line_error(good, tmp_path, edit, match):
    _one_line_error(_rewrite(good, tmp_path / "bad.exr", channels=edit), match)


def test_truncated_or_plain_files_are_one_line_errors(good, tmp_path):
    cut = tmp_path / "cut.exr"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    _one_line_error(cut, "cannot read as OpenEXR")
    plain = write_spectral_exr(tmp_path / "plain.exr", np.ones((2, 2, 3), np.float32), [500, 510, 520])
    _one_line_error(plain, "holds no light-group bands")


@pytest.mark.parametrize("call, match", [
    (lambda sg, p: write_spectral_exr(p, np.zeros((2, 4, 9), np.float32), sg.wavelengths, groups=sg),
     "band images are (3, 4)"),
    (lambda sg, p: write_spectral_exr(p, np.zeros((3, 4, 8), np.float32), sg.wavelengths[:8], groups=sg),
     "grid of 9 wavelengths"),
    (lambda sg, p: write_spectral_exr(p, np.zeros((3, 4, 9), np.float32), sg.wavelengths, groups="x"),
     "groups must be SpectralGroups"),
    (lambda sg, p: write(p, make_groups(["x" * 300])), "longer than 255 bytes"),
    (lambda sg, p: make_groups(["a", "a"]), "distinct names"),
    (lambda sg, p: make_groups([""]), "non-empty string"),
    (lambda sg, p: SpectralGroups(sg.groups, sg.G[:, :4], sg.wavelengths, sg.band_centers_nm[:4]),
     "bands must be an (H, W, 4) array"),
    (lambda sg, p: SpectralGroups(sg.groups, sg.G * np.nan, sg.wavelengths, sg.band_centers_nm),
     "G: expected finite numbers"),
])
def test_bad_writer_input(tmp_path, call, match):
    with pytest.raises(SpectralError, match=match.replace("(", r"\(").replace(")", r"\)")):
        call(make_groups(["key"]), tmp_path / "x.exr")
