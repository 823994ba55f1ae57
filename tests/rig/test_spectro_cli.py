"""`spectracad measure --instrument spectroradiometer` on the simulated rig (pty simulators)."""

import numpy as np

import spectral
from app.cli import main
from rig.journal import Journal
from rig.plan import make_grid
from rig.sim.rig import SimRig
from rig.spectro_acquire import run_simulated_spectro, spectro_plan
from rig.spectro_reduce import read_spectral_samples

SPECTRO = ["measure", "--simulate", "--instrument", "spectroradiometer", "--step", "45",
           "--sample", "plastic", "--white-every", "3"]


def test_dry_run_prints_plan_size_and_duration_bounds(capsys):
    assert main(SPECTRO + ["--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "5 poses x 1 spectrum" in out and "(spectroradiometer)" in out
    assert "estimated duration: at most" in out and "at least" in out


def test_measure_writes_bands_and_spectral_samples_and_resume_is_idempotent(tmp_path):
    out = tmp_path / "p.h5"
    assert main(SPECTRO + ["--out", str(out), "--seed", "3"]) == 0
    m = spectral.MeasuredBRDF.load(out)
    assert m.n_bands == spectral.BandModel.default().n_bands and m.isotropic
    assert m.provenance["instrument"] == "spectroradiometer"
    s = read_spectral_samples(out)
    assert s.brdf.shape == (5, 101) and np.all(s.brdf > 0)
    assert main(["measure", "--resume", f"{out}.run"]) == 0        # nothing left to do
    np.testing.assert_array_equal(spectral.MeasuredBRDF.load(out).signals, m.signals)
    np.testing.assert_array_equal(read_spectral_samples(out).brdf, s.brdf)


def test_resume_of_an_interrupted_run_completes_it(tmp_path):
    run_dir, holder = tmp_path / "p.h5.run", []

    def stop_after_two(p):
        if p.steps_done == 2:
            holder[0].abort()

    plan = spectro_plan(make_grid(45.0, isotropic=True), white_every=3)
    r = run_simulated_spectro(plan, run_dir, sample="plastic", seed=3,
                              on_progress=stop_after_two, runner_hook=holder.append)
    assert r.state == "aborted"
    assert main(["measure", "--resume", str(run_dir), "--out", str(tmp_path / "p.h5")]) == 0
    with Journal(run_dir) as j:
        assert [s.step for s in j.samples()] == list(range(len(plan.steps)))
    assert read_spectral_samples(tmp_path / "p.h5").brdf.shape == (plan.n_poses, 101)


def test_hardware_spectroradiometer_run_is_refused_with_the_reason(tmp_path, capsys):
    cfg = tmp_path / "rig.toml"
    cfg.write_text("")
    args = ["measure", "--config", str(cfg), "--instrument", "spectroradiometer", "--step",
            "45", "--out", str(tmp_path / "x.h5")]
    assert main(args) == 2
    assert "[spectroradiometer] port" in capsys.readouterr().err


def test_hardware_path_measures_through_the_configured_ports(tmp_path, monkeypatch):
    """`measure --config rig.toml --instrument spectroradiometer`: the hardware code path
    (open_devices from the config's ports, homing, operator prompts) against the pty
    simulators, which stand in for the devices on those ports."""
    import math

    from rig.sim.samples import sample_from_spec, spectralon
    from rig.sim.timing import SimClock
    from rig.sim.world import SimWorld

    virtual, white = sample_from_spec("plastic"), spectralon()
    world = SimWorld(virtual, clock=SimClock(math.inf))
    with SimRig(virtual, world=world, seed=1) as rig:
        ports = rig.ports
        cfg = tmp_path / "rig.toml"
        cfg.write_text(f'''[stages.light]\nport = "{ports['light']}"\n[stages.sample]
port = "{ports['sample']}"\n[spectroradiometer]\nport = "{ports['spectro']}"\n''')
        prompts = []

        def operator(prompt):  # the operator puts the asked-for target on the table
            prompts.append(prompt)
            world.sample = white if "white reference" in prompt else virtual
            return ""

        monkeypatch.setattr("builtins.input", operator)
        out = tmp_path / "hw.h5"
        args = ["measure", "--config", str(cfg), "--instrument", "spectroradiometer",
                "--step", "45", "--symmetry", "isotropic", "--white-every", "3", "--out", str(out)]
        assert main(args) == 0
    m = spectral.MeasuredBRDF.load(out)
    assert m.provenance["instrument"] == "spectroradiometer" and m.isotropic
    assert any("white reference" in p for p in prompts) and math.isfinite(float(m.signals.max()))
    s = read_spectral_samples(out)
    assert np.all(s.brdf > 0)


def test_scene_driven_dry_run_reports_the_saving(tmp_path, capsys):
    scene = tmp_path / "g.npz"
    rng = np.random.default_rng(0)
    np.savez(scene, theta_i=rng.uniform(0.2, 0.5, 50), phi_i=rng.uniform(0, 1, 50),
             theta_o=rng.uniform(0.0, 0.3, 50), phi_o=rng.uniform(0, 1, 50))
    assert main(["measure", "--simulate", "--instrument", "spectroradiometer", "--step", "30",
                 "--symmetry", "anisotropic", "--scene", str(scene), "--dry-run"]) == 0
    line = capsys.readouterr().out.split("scene-driven: ")[1]
    saved, total = float(line.split()[5]), float(line.split()[8])
    assert 0 < saved < total
