"""`spectracad measure` and `spectracad rig` on the simulated rig."""

import re

import numpy as np
import pytest

import spectral
from app.cli import main
from rig.plan import parse_bands


def test_dry_run_prints_plan_size_and_duration(capsys):
    assert main(["measure", "--simulate", "--sample", "lambert:0.5", "--step", "45",
                 "--bands", "1,8,16", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"5 poses x 3 bands \+ (\d+) white reference = (\d+) samples", out)
    white, total = map(int, re.search(r"\+ (\d+) white reference = (\d+) samples", out).groups())
    assert total == 15 + white and white > 0 and "estimated duration" in out


def test_simulated_measure_writes_a_material_and_resume_is_idempotent(tmp_path, capsys):
    out = tmp_path / "l.h5"
    args = ["measure", "--simulate", "--sample", "lambert:0.5", "--step", "45",
            "--bands", "2-3", "--out", str(out), "--seed", "1"]
    assert main(args) == 0
    m = spectral.MeasuredBRDF.load(out)
    assert m.n_bands == 2 and m.isotropic
    assert main(["measure", "--resume", f"{out}.run"]) == 0       # nothing left to do
    np.testing.assert_array_equal(spectral.MeasuredBRDF.load(out).signals, m.signals)
    assert main(args) == 2                                         # run dir exists: refused
    assert "--resume" in capsys.readouterr().err


def test_scene_driven_dry_run_reports_the_saving(tmp_path, capsys):
    scene = tmp_path / "g.npz"
    rng = np.random.default_rng(0)
    np.savez(scene, theta_i=rng.uniform(0.2, 0.5, 50), phi_i=rng.uniform(0, 1, 50),
             theta_o=rng.uniform(0.0, 0.3, 50), phi_o=rng.uniform(0, 1, 50),
             hit=np.ones(50, bool))
    assert main(["measure", "--simulate", "--symmetry", "anisotropic", "--step", "30",
                 "--bands", "1", "--scene", str(scene), "--dry-run"]) == 0
    assert "scene-driven:" in capsys.readouterr().out


def test_parse_bands():
    assert parse_bands("all", 4) == (0, 1, 2, 3)
    assert parse_bands("1,3-4", 4) == (0, 2, 3)
    with pytest.raises(ValueError, match="outside 1..4"):
        parse_bands("5", 4)
    with pytest.raises(ValueError, match="not a filter number"):
        parse_bands("x", 4)


def test_rig_manual_control_on_the_simulator(capsys):
    assert main(["rig", "jog", "tilt", "5", "--simulate"]) == 0
    assert "tilt +5.000°" in capsys.readouterr().out
    assert main(["rig", "filter", "3", "--simulate"]) == 0
    assert "filter 3" in capsys.readouterr().out
    assert main(["rig", "snap", "--simulate"]) == 0
    assert "frame (64, 64) uint16" in capsys.readouterr().out
    assert main(["rig", "ports"]) == 0
    assert main(["rig", "jog", "elbow", "1", "--simulate"]) == 2


def test_resume_with_another_sample_is_refused(tmp_path, capsys):
    from rig.journal import Journal
    from rig.ordering import order_plan
    from rig.plan import build_plan, make_grid
    from rig.simulate import run_simulated

    plan = order_plan(build_plan(make_grid(45.0, isotropic=True), (0, 8), white_every=2))
    run_dir = tmp_path / "p.h5.run"

    def abort_at_once(runner):
        runner.abort()

    assert run_simulated(plan, run_dir, sample="plastic",
                         runner_hook=abort_at_once).state == "aborted"
    assert main(["measure", "--resume", str(run_dir), "--sample", "lambert:0.5"]) == 2
    err = capsys.readouterr().err
    assert "This run measured sample 'plastic'; the rig now holds 'lambert:0.5'" in err
    with Journal(run_dir) as j:
        assert j.meta("sample") == "plastic"
    assert main(["measure", "--resume", str(run_dir), "--sample", "plastic"]) == 0
