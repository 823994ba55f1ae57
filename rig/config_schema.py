"""The typed schema of ``rig.toml``: every section, key, type and range, checked before
the configuration is built.

A typo must never fall back to a default: ``pulses_per_degre = [800, 800]`` left at 400
pulses/° moves the stages to the wrong angles and labels the data with the intended ones.
:func:`check_config` refuses unknown sections and keys (naming the nearest valid one,
:func:`difflib.get_close_matches`), values of the wrong type and values out of range,
each with one line naming the section, the key and the expectation.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass

from rig.drivers.photoresearch_pr655 import N_SAMPLES
from rig.errors import RigError
from rig.kinematics import AXES
from rig.plan import HDRPolicy
from rig.timing import TimingModel


@dataclass(frozen=True)
class Num:
    """A finite number in [lo, hi] (``lo_open``: lo excluded); ``integer``: an int."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    integer: bool = False

    def check(self, value, where: str) -> None:
        kind = "an integer" if self.integer else "a number"
        ok_type = isinstance(value, int) if self.integer else isinstance(value, int | float)
        if isinstance(value, bool) or not ok_type:
            raise RigError(f"{where} must be {kind}, got {value!r}")
        low_bad = value <= self.lo if self.lo_open else value < self.lo
        if not math.isfinite(value) or low_bad or value > self.hi:
            bracket = "(" if self.lo_open else "["
            raise RigError(f"{where} must be {kind} in {bracket}{self.lo:g}, {self.hi:g}], "
                           f"got {value!r}")


@dataclass(frozen=True)
class Str:
    """A string; ``choices``: one of them."""

    choices: tuple[str, ...] = ()

    def check(self, value, where: str) -> None:
        if not isinstance(value, str):
            raise RigError(f"{where} must be a string, got {value!r}")
        if self.choices and value not in self.choices:
            raise RigError(f"{where} must be one of {list(self.choices)}, got {value!r}"
                           + _suggest(value, self.choices))


@dataclass(frozen=True)
class Seq:
    """A list of ``item`` values (``length`` of them, when given)."""

    item: Num
    length: int | None = None

    def check(self, value, where: str) -> None:
        if not isinstance(value, list) or (self.length is not None and
                                           len(value) != self.length):
            n = f"{self.length} " if self.length else ""
            raise RigError(f"{where} must be a list of {n}numbers, got {value!r}")
        for i, v in enumerate(value):
            self.item.check(v, f"{where}[{i}]")


ANGLE = Num(-360.0, 360.0)
EXPOSURE = Num(1e-6, 3600.0)
_HDR = {"start_s": EXPOSURE, "min_s": EXPOSURE, "max_s": EXPOSURE,
        "factor": Num(1.0, 1000.0, lo_open=True), "low_fraction": Num(0.0, 1.0, lo_open=True),
        "target_snr": Num(0.0, 1e7), "noise_floor": Num(0.0, 1.0),
        "max_frames": Num(1, 1000, integer=True), "expected_frames": Num(1.0, 1000.0)}
_TIMING = {f.name: Num(1, 1000, integer=True) if f.type in (int, "int")
           else Num(0.0, 1e9) for f in dataclasses.fields(TimingModel)}
_TIMING["pulses_per_degree"] = Num(1.0, 1e5)

#: section -> key -> checker (a dict: a sub-table)
SCHEMA = {
    "name": Str(),
    "geometry": {"min_separation_deg": Num(0.0, 90.0),
                 "limits_deg": {a: Seq(ANGLE, 2) for a in AXES}},
    "stages": {ctrl: {"port": Str(), "pulses_per_degree": Seq(Num(1.0, 1e5), 2)}
               for ctrl in ("light", "sample")},
    "filters": {"port": Str(), "positions": Num(1, 32, integer=True),
                "band_slots": Seq(Num(1, 32, integer=True))},
    "spectroradiometer": {"port": Str(), "model": Str(tuple(N_SAMPLES))},
    "camera": {"backend": Str(("dcam", "micromanager", "sim")),
               "roi": Seq(Num(0, 100_000, integer=True), 4),
               "full_scale": Num(1.0, 2.0 ** 32), "gain_e_per_dn": Num(0.0, 1e4, lo_open=True),
               "read_noise_dn": Num(0.0, 1e4)},
    "hdr": {f.name: _HDR.get(f.name, Num()) for f in dataclasses.fields(HDRPolicy)},
    "timing": _TIMING,
}


def _suggest(name: str, known) -> str:
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _walk(data: dict, schema: dict, where: str) -> None:
    for key, value in data.items():
        here = f"{where}.{key}" if where else key
        if key not in schema:
            what = f"[{where}]" if where else "the top level"
            raise RigError(f"unknown key '{key}' in {what}{_suggest(key, schema)}; "
                           f"known: {', '.join(schema)}")
        spec = schema[key]
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise RigError(f"[{here}] must be a table, got {value!r}")
            _walk(value, spec, here)
        else:
            spec.check(value, f"[{where}] {key}" if where else key)


def _cross_checks(data: dict) -> None:
    for axis, (lo, hi) in data.get("geometry", {}).get("limits_deg", {}).items():
        if lo >= hi:
            raise RigError(f"[geometry.limits_deg] {axis} must be [low, high] with low < high, "
                           f"got {[lo, hi]}")
    hdr = {**dataclasses.asdict(HDRPolicy()), **data.get("hdr", {})}
    if not hdr["min_s"] <= hdr["start_s"] <= hdr["max_s"]:
        raise RigError(f"[hdr] exposures must satisfy min_s <= start_s <= max_s, got "
                       f"{hdr['min_s']}, {hdr['start_s']}, {hdr['max_s']}")
    filters = data.get("filters", {})
    positions = filters.get("positions", 16)
    bad = [s for s in filters.get("band_slots", []) if s > positions]
    if bad:
        raise RigError(f"[filters] band_slots {bad} exceed positions = {positions}")
    roi = data.get("camera", {}).get("roi")
    if roi is not None and min(roi[2:]) <= 0:
        raise RigError(f"[camera] roi must be [x, y, width, height] with width, height > 0, "
                       f"got {roi}")


def check_config(data: dict) -> None:
    """Refuse (:class:`RigError`, one line) anything ``data`` (parsed TOML) holds that the
    schema does not allow: unknown sections and keys, wrong types, values out of range."""
    if not isinstance(data, dict):
        raise RigError(f"the configuration must be a table, got {type(data).__name__}")
    _walk(data, SCHEMA, "")
    _cross_checks(data)
