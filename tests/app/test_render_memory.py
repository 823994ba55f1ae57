"""Render memory estimate and refusal (issue 14: 20000×20000 was killed for memory)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.cli import main
from app.core.render_memory import RenderTooLarge, check_render_memory, estimate_bytes
from app.core.settings import LightSpec, RenderSettings
from bench.render_memory import bytes_per_pixel

#: the model may be off by this factor from a measured peak (allocator, numpy temporaries)
MODEL_FACTOR = 2.0


@pytest.mark.parametrize(("width", "height", "expect"), [
    (20000, 20000, "needs about 72.6 GB"), (32000, 12500, "needs about 72.6 GB"),
    (40000, 10000, "argument --width"),  # beyond the schema's 32768 pixels a side
])
def test_huge_render_is_refused_in_one_line(capsys, data_dir, tmp_path, width, height, expect):
    try:
        code = main(["render", str(data_dir / "cad" / "screw.step"), "--out", str(tmp_path / "x.png"),
                     "--width", str(width), "--height", str(height), "--max-memory-gb", "16"])
    except SystemExit as exc:  # argparse's refusal
        code = exc.code
    lines = capsys.readouterr().err.splitlines()
    assert code == 2
    assert len(lines) == 1 and "error:" in lines[0] and expect in lines[0]
    if "GB" in expect:
        assert lines[0].startswith(f"error: render {width}×{height}: ")
        assert "limit of 16.0 GB" in lines[0] and "--max-memory-gb" in lines[0]
    assert not (tmp_path / "x.png").exists()


def test_default_limit_from_available_memory():
    with pytest.raises(RenderTooLarge, match="of the memory available now"):
        check_render_memory(RenderSettings().with_(width=32768, height=32768))


def test_limit_can_be_raised():
    s = RenderSettings().with_(width=4000, height=3000)
    with pytest.raises(RenderTooLarge):
        check_render_memory(s, limit_bytes=1 << 30)
    assert check_render_memory(s, limit_bytes=4 << 30) == estimate_bytes(4000, 3000)


def test_spectral_export_and_lights_count():
    lights = tuple(LightSpec(group=g) for g in ("a", "b", "c"))
    s = RenderSettings().with_(width=1000, height=1000, lights=lights)
    assert check_render_memory(s, limit_bytes=1 << 40, n_wavelengths=81) == estimate_bytes(
        1000, 1000, n_lights=3, n_groups=3, n_wavelengths=81)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 5000), st.integers(1, 5000), st.integers(1, 8), st.integers(0, 401))
def test_estimate_grows_with_every_input(w, h, lights, samples):
    base = estimate_bytes(w, h, n_lights=lights, n_groups=lights, n_wavelengths=samples)
    assert estimate_bytes(w + 1, h, n_lights=lights, n_groups=lights, n_wavelengths=samples) > base
    assert estimate_bytes(w, h, n_lights=lights + 1, n_groups=lights, n_wavelengths=samples) > base
    assert estimate_bytes(w, h, n_lights=lights, n_groups=lights, n_wavelengths=samples + 1) > base


@pytest.mark.parametrize("spectral", [False, True])
def test_model_matches_a_measured_render(data_dir, spectral):
    """The constants stay within MODEL_FACTOR of the traced peak of a real small render."""
    measured = bytes_per_pixel(str(data_dir / "cad" / "screw.step"), spectral=spectral)
    model = estimate_bytes(1, 1, n_wavelengths=81 if spectral else 0)
    assert model / MODEL_FACTOR <= measured <= model * MODEL_FACTOR, (measured, model)
