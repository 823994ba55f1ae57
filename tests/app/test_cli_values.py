"""Command-line values (issue 14): every numeric option refuses hostile values in one line, exit 2."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.cli import build_parser, main
from app.cli import values as V

#: arguments a subcommand needs before its options are reached (positionals, required groups)
PREFIX = {"measure": ["--simulate", "--dry-run"], "info": ["x.h5"],
          "import-brdf": ["x.bsdf", "--out", "y.h5"], "display-info": ["sRGB"], "rig": ["status"]}
#: refused by every numeric option
ALWAYS_BAD = ("nan", "-nan", "text", "", "-inf", "1,5", "0x10")
#: refused unless the option's range allows them (0, -1, inf, huge)
MAYBE_BAD = ("0", "-1", "inf", "1e400", "99999999999999999999999", "1e300")


def _numeric_options() -> list[tuple[str, str, object]]:
    """(subcommand, option string, type) of every option with a type= of every subcommand."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, parser in sub.choices.items():
        for action in parser._actions:
            if action.type is not None and action.option_strings:
                out.append((name, action.option_strings[-1], action.type))
    return out


NUMERIC = _numeric_options()
IDS = [f"{c} {o}" for c, o, _ in NUMERIC]


def _run(capsys, argv: list[str]) -> tuple[int, list[str]]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    _run.out = captured.out
    return code, captured.err.splitlines()


def _assert_one_line_error(code, lines, what: str) -> None:
    assert code == 2, f"{what}: exit {code}, stderr {lines}"
    assert len(lines) == 1 and "error:" in lines[0], f"{what}: {lines}"
    assert "Traceback" not in lines[0]


def test_every_subcommand_has_numeric_options_walked():
    commands = {c for c, _, _ in NUMERIC}
    assert {"measure", "render", "demo", "display-info", "import-brdf", "rig"} <= commands
    assert len(NUMERIC) >= 20


@pytest.mark.parametrize(("command", "option", "kind"), NUMERIC, ids=IDS)
def test_no_bare_int_or_float(command, option, kind):
    """A bare int/float takes nan, inf and any size: every numeric option has a validator."""
    assert kind not in (int, float), f"{command} {option} has type={kind.__name__}"


@pytest.mark.parametrize(("command", "option", "kind"), NUMERIC, ids=IDS)
def test_hostile_values_one_line_exit_2(capsys, command, option, kind):
    for value in ALWAYS_BAD:
        code, lines = _run(capsys, [command, *PREFIX.get(command, []), option, value])
        _assert_one_line_error(code, lines, f"{command} {option} {value!r}")
        assert option in lines[0]
    for value in MAYBE_BAD:
        try:
            parsed = kind(value)
        except argparse.ArgumentTypeError:
            code, lines = _run(capsys, [command, *PREFIX.get(command, []), option, value])
            _assert_one_line_error(code, lines, f"{command} {option} {value!r}")
            continue
        # accepted: a real number in range, never NaN; inf only where it means "unbounded"
        assert not (isinstance(parsed, float) and math.isnan(parsed))
        assert math.isfinite(parsed) or option == "--accel", f"{command} {option} took {value}"


@pytest.mark.parametrize("argv", [
    ["--step", "0"], ["--step", "1000"], ["--step", "0.5"], ["--step", "0.01"],
    ["--white-every", "0"], ["--step", "-20"], ["--theta-max", "90"], ["--margin", "-1"],
])
def test_measure_issue_cases(capsys, argv):
    code, lines = _run(capsys, ["measure", "--simulate", "--dry-run", *argv])
    _assert_one_line_error(code, lines, " ".join(argv))


def _scene_files(tmp_path):
    ok = {k: np.zeros((1, 4, 4), np.float32) for k in ("theta_i", "phi_i")}
    ok |= {k: np.full((4, 4), 0.3, np.float32) for k in ("theta_o", "phi_o")}
    files = {"garbage.npz": b"garbage \x00\xff", "empty.npz": b""}
    for name, content in files.items():
        (tmp_path / name).write_bytes(content)
    np.savez(tmp_path / "missing.npz", theta_i=ok["theta_i"])
    np.savez(tmp_path / "nan.npz", **{k: np.full_like(v, np.nan) for k, v in ok.items()})
    np.savez(tmp_path / "text.npz", **(ok | {"phi_o": np.array(["a", "b"])}))
    np.savez(tmp_path / "shapes.npz", **(ok | {"phi_o": np.zeros((3, 5))}))
    np.savez(tmp_path / "hit.npz", **ok, hit=np.ones((2, 7), bool))
    np.savez(tmp_path / "missed.npz", **ok, hit=np.zeros((4, 4), bool))
    np.save(tmp_path / "pickle.npy", np.array([{"a": 1}], dtype=object))
    (tmp_path / "pickle.npy").rename(tmp_path / "pickle.npz")
    return sorted(p.name for p in tmp_path.iterdir()) + ["no-such.npz"]


def test_measure_scene_files(capsys, tmp_path):
    for name in _scene_files(tmp_path):
        code, lines = _run(capsys, ["measure", "--simulate", "--dry-run", "--scene",
                                    str(tmp_path / name)])
        _assert_one_line_error(code, lines, name)
        assert "--scene" in lines[0]


def test_measure_scene_file_sound(capsys, tmp_path):
    """The checks let a sound G-buffer through (a plan of some cells)."""
    theta = np.full((1, 4, 4), 0.3, np.float32)
    np.savez(tmp_path / "g.npz", theta_i=theta, phi_i=theta, theta_o=theta[0], phi_o=theta[0],
             hit=np.ones((4, 4), bool))
    code, lines = _run(capsys, ["measure", "--simulate", "--dry-run", "--scene",
                                str(tmp_path / "g.npz")])
    assert code == 0, lines
    assert "scene-driven" in _run.out


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=12) | st.floats().map(repr) | st.integers().map(str))
def test_validators_take_or_refuse_in_range(text):
    """Property: a validator returns a value in its range or raises ArgumentTypeError."""
    checks = [(V.float_in(0, 90, lo_open=True), lambda v: 0 < v <= 90),
              (V.positive_float, lambda v: 0 < v < math.inf),
              (V.finite_float, math.isfinite),
              (V.int_in(1, 64), lambda v: 1 <= v <= 64),
              (V.pixels, lambda v: 1 <= v <= V.MAX_PIXELS_SIDE)]
    for parse, ok in checks:
        try:
            value = parse(text)
        except argparse.ArgumentTypeError:
            continue
        assert ok(value), (text, value)
