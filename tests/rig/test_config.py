"""rig.toml: parsing, defaults, round trip, errors that name the key."""

import pytest

from rig.config import RigConfig, config_from_dict, load_config
from rig.errors import RigError

TOML = """
name = "seed rig"
[geometry]
min_separation_deg = 12
limits_deg = { yaw = [-80, 80] }
[stages.light]
port = "/dev/ttyUSB0"
pulses_per_degree = [400, 800]
[stages.sample]
port = "/dev/ttyUSB1"
[filters]
port = "/dev/ttyUSB2"
positions = 12
band_slots = [2, 3, 4]
[camera]
backend = "dcam"
roi = [10, 20, 30, 40]
[hdr]
start_s = 0.1
[timing]
stage_speed_pps = 8000
"""


def test_rig_toml_is_parsed_with_defaults(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(TOML)
    c = load_config(path)
    assert c.name == "seed rig" and c.geometry.min_separation_deg == 12
    assert c.geometry.limits_deg["yaw"] == (-80, 80) and c.geometry.limits_deg["arm"] == (10, 170)
    assert c.pulses_per_degree() == {"arm": 400, "yaw": 800, "tilt": 400, "spin": 400}
    assert c.slot(0) == 2 and c.roi == (10, 20, 30, 40) and c.filter_positions == 12
    assert c.hdr.start_s == 0.1 and c.timing.stage_speed_pps == 8000
    assert config_from_dict(c.to_dict()) == c
    assert RigConfig().slot(3) == 4


@pytest.mark.parametrize("text, match", [
    ("[hdr]\nstart = 1", r"unknown key 'start' in \[hdr\] \(did you mean 'start_s'\?\)"),
    ("[geometry]\nlimits_deg = { elbow = [0, 1] }",
     r"unknown key 'elbow' in \[geometry.limits_deg\]"),
    ("[stages.light]\npulses_per_degree = [0, 400]",
     r"\[stages.light\] pulses_per_degree\[0\] must be a number in \[1, 100000\], got 0"),
    ("name = ", "not valid TOML"),
])
def test_bad_config_names_the_problem(tmp_path, text, match):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigError, match=match):
        load_config(path)


def test_open_devices_needs_ports_and_a_real_camera():
    from rig.config import open_devices

    with pytest.raises(RigError, match="ports missing"):
        open_devices(RigConfig())


def test_spectroradiometer_section_round_trips_and_checks_the_model(tmp_path):
    c = config_from_dict({"spectroradiometer": {"port": "/dev/ttyUSB3", "model": "PR-670"}})
    assert (c.spectro_port, c.spectro_model) == ("/dev/ttyUSB3", "PR-670")
    assert config_from_dict(c.to_dict()) == c
    with pytest.raises(RigError, match="model must be one of"):
        config_from_dict({"spectroradiometer": {"model": "PR-999"}})
    with pytest.raises(RigError, match=r"unknown key 'baud' in \[spectroradiometer\]"):
        config_from_dict({"spectroradiometer": {"baud": 9600}})


def test_open_devices_for_the_spectroradiometer_needs_its_port():
    from rig.config import open_devices

    stages = {"stages": {"light": {"port": "/dev/null-a"}, "sample": {"port": "/dev/null-b"}}}
    with pytest.raises(RigError, match=r"ports missing for \['spectroradiometer'\]"):
        open_devices(config_from_dict(stages), "spectroradiometer")
    with pytest.raises(RigError, match="unknown instrument"):
        open_devices(config_from_dict(stages), "bolometer")


@pytest.mark.parametrize("text, match", [
    ("[stages.light]\npulses_per_degre = [800, 800]",
     r"unknown key 'pulses_per_degre' in \[stages.light\] \(did you mean 'pulses_per_degree'"),
    ("[stages.sample]\npulses_per_degree = [400]", "must be a list of 2 numbers"),
    ("[filters]\npositon = 12", r"did you mean 'positions'"),
    ("[filters]\npositions = 6\nband_slots = [1, 7]", r"band_slots \[7\] exceed positions = 6"),
    ("[camera]\nfull_scal = 4095", r"did you mean 'full_scale'"),
    ("[camera]\nroi = [0, 0, 0, 10]", "width, height > 0"),
    ("[camera]\nbackend = \"dcma\"", r"did you mean 'dcam'"),
    ("[geometry]\nmin_separaton_deg = 10", r"did you mean 'min_separation_deg'"),
    ("[geometry]\nlimits_deg = { yaw = [95, -95] }", "low < high"),
    ("[geometry]\nlimits_deg = { yaw = [-500, 95] }", r"must be a number in \[-360, 360\]"),
    ("[cameras]\nbackend = \"dcam\"", r"unknown key 'cameras' in the top level \(did you mean "
                                       r"'camera'"),
    ("[hdr]\nstart_s = 20.0", "min_s <= start_s <= max_s"),
    ("[hdr]\nmin_s = 0.0", r"\[hdr\] min_s must be a number in \[1e-06, 3600\]"),
    ("[hdr]\nmax_frames = 2.5", r"\[hdr\] max_frames must be an integer"),
    ("[timing]\nstage_speed_pps = \"fast\"", "must be a number"),
    ("[filters]\npositions = true", "must be an integer"),
    ("camera = 3", r"\[camera\] must be a table"),
])
def test_rig_toml_is_strict(tmp_path, text, match):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigError, match=match) as info:
        load_config(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_a_typo_stops_a_hardware_measure_before_any_device_opens(tmp_path, capsys):
    from app.cli import main

    path = tmp_path / "rig.toml"
    path.write_text('[stages.light]\nport = "/dev/nonexistent"\npulses_per_degre = [800, 800]\n')
    assert main(["measure", "--config", str(path), "--step", "45", "--out",
                 str(tmp_path / "x.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'pulses_per_degree'" in err[0]


def test_rig_config_check_prints_the_effective_configuration(tmp_path, capsys):
    import tomllib

    from app.cli import main

    path = tmp_path / "rig.toml"
    path.write_text(TOML)
    assert main(["rig", "config", "--check", "--config", str(path)]) == 0
    text = capsys.readouterr().out
    assert "valid" in text.splitlines()[0]
    effective = config_from_dict(tomllib.loads(text))
    assert effective == load_config(path)
    assert effective.hdr.max_frames == 8 and "max_frames = 8" in text      # defaults shown
    path.write_text("[filters]\npositon = 12\n")
    assert main(["rig", "config", "--check", "--config", str(path)]) == 2
    assert "did you mean 'positions'" in capsys.readouterr().err


def _config_documents():
    """Documents near the schema: its own sections and keys, misspelt ones, and values of
    every TOML type (in and out of range)."""
    from hypothesis import strategies as st

    from rig.config_schema import SCHEMA

    names = set()

    def collect(d):
        for k, v in d.items():
            names.add(k)
            if isinstance(v, dict):
                collect(v)
    collect(SCHEMA)
    key = st.sampled_from(sorted(names)) | st.sampled_from(sorted(names)).map(lambda k: k[:-1])
    scalar = (st.integers(-10**6, 10**6) | st.floats(allow_nan=True) | st.booleans()
              | st.text(max_size=8) | st.sampled_from(["dcam", "sim", "PR-655"]))
    value = st.recursive(scalar, lambda inner: st.lists(inner, max_size=5)
                         | st.dictionaries(key, inner, max_size=4), max_leaves=12)
    return st.dictionaries(key, value, max_size=6)


def test_any_document_is_a_config_or_one_rig_error():
    from hypothesis import given, settings

    @settings(max_examples=200, deadline=None)
    @given(_config_documents())
    def check(doc):
        try:
            c = config_from_dict(doc)
        except RigError as exc:
            assert "\n" not in str(exc)
            return
        assert config_from_dict(c.to_dict()) == c
    check()
