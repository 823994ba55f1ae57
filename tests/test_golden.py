"""Behaviour unchanged: today's outputs against the golden outputs recorded before the
consolidation (issue 11). See tests/golden/make_golden.py for the cases."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.golden import compare, make_golden

GOLDEN = Path(__file__).parent / "data" / "golden"


@pytest.mark.slow
@pytest.mark.parametrize("case", [*make_golden.CASES, "measure"])
def test_outputs_match_golden(case, tmp_path, monkeypatch):
    monkeypatch.setenv("SPECTRACAD_MESH_WORKER", "0")
    make_golden.generate(tmp_path, [case])
    ref = GOLDEN / f"{case}.npz"
    results = [r for r in compare.compare_dirs(GOLDEN, tmp_path, [case])]
    assert ref.exists() and results, f"no golden output for {case}"
    bad = [r.line() for r in results if not r.ok]
    assert not bad, "\n".join(bad)


def test_comparison_catches_a_change():
    import numpy as np

    ref = np.linspace(0, 100, 30, dtype=np.float32).reshape(10, 3)
    assert compare.compare_arrays("c", "XYZ", ref, ref.copy()).identical
    nudged = ref.copy()
    nudged[4, 1] *= 1 + 1e-7  # float-order noise: within tolerance
    assert compare.compare_arrays("c", "XYZ", ref, nudged).ok
    nudged[4, 1] *= 1.01
    assert not compare.compare_arrays("c", "XYZ", ref, nudged).ok
    srgb = np.zeros((2, 2, 3), np.uint8)
    assert not compare.compare_arrays("c", "srgb", srgb, srgb + 1).ok
