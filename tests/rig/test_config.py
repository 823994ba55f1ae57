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
    ("[hdr]\nstart = 1", r"\[hdr\]: unknown keys \['start'\]"),
    ("[geometry]\nlimits_deg = { elbow = [0, 1] }", "unknown axes"),
    ("[stages.light]\npulses_per_degree = [0, 400]", "two positive"),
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
    with pytest.raises(RigError, match=r"unknown keys \['baud'\]"):
        config_from_dict({"spectroradiometer": {"baud": 9600}})


def test_open_devices_for_the_spectroradiometer_needs_its_port():
    from rig.config import open_devices

    stages = {"stages": {"light": {"port": "/dev/null-a"}, "sample": {"port": "/dev/null-b"}}}
    with pytest.raises(RigError, match=r"ports missing for \['spectroradiometer'\]"):
        open_devices(config_from_dict(stages), "spectroradiometer")
    with pytest.raises(RigError, match="unknown instrument"):
        open_devices(config_from_dict(stages), "bolometer")
