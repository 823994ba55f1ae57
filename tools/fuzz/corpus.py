"""The crafted corpus of hostile inputs (tests/data/fuzz): one file per case, by category.

Each case is a small file built from a sound one (the bundled matte-paint material, the demo
STEP part, default settings, a smooth SPD) with one defect found in the reliability review
(issue 14): truncations, wrong types, non-finite values, huge declared sizes, deep nesting.
``python -m tools.fuzz.corpus tests/data/fuzz`` rewrites them (deterministic).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MATERIAL = ROOT / "spectral" / "brdf" / "data" / "matte-paint.h5"
STEP = ROOT / "tests" / "data" / "cad" / "red_cube_blue_cylinder.step"
IGES = ROOT / "tests" / "data" / "cad" / "DERIVED_two_bodies.igs"
DEEP = "[" * 50_000 + "]" * 50_000


def _material_edits():
    def replace(name, fn):
        def edit(f):
            data = fn(f[name][()])
            del f[name]
            f.create_dataset(name, data=data)
        return edit

    def attr(name, value):
        return lambda f: f.attrs.__setitem__(name, value)

    def regroup(f):
        del f["signals"]
        f.create_group("signals")

    def huge(f):
        del f["signals"]
        f.create_dataset("signals", shape=(1000, 1000, 1000, 16), dtype="f4", chunks=(8, 8, 8, 16))

    return {
        "calibration_array": attr("calibration_scale", np.ones(3)),
        "calibration_nan": attr("calibration_scale", np.nan),
        "calibration_text": attr("calibration_scale", "1.0"),
        "signals_float16": replace("signals", lambda a: a.astype(np.float16)),
        "signals_nan": replace("signals", lambda a: np.where(a > a.mean(), np.nan, a)),
        "signals_inf": replace("signals", lambda a: np.where(a > a.mean(), np.inf, a)),
        "signals_negative": replace("signals", lambda a: -a),
        "signals_group": regroup,
        "signals_huge": huge,
        "provenance_deep": attr("provenance", DEEP),
        "isotropic_text": attr("isotropic", "False"),
        "reciprocal_seven": attr("reciprocal", 7),
        "H_zero": replace("bands/H", np.zeros_like),
        "H_infrared": replace("bands/wavelengths", lambda a: a + 700.0),
        "grid_nan": replace("grid/theta_i", lambda a: np.where(np.arange(a.size) == 1, np.nan, a)),
        "version_future": attr("format_version", "9.0"),
    }


def write_materials(out: Path) -> None:
    import h5py

    raw = MATERIAL.read_bytes()
    for name, edit in _material_edits().items():
        path = out / f"material_{name}.h5"
        path.write_bytes(raw)
        with h5py.File(path, "a") as f:
            edit(f)
    (out / "material_truncated.h5").write_bytes(raw[: len(raw) // 2])
    flipped = bytearray(raw)
    for at in range(200, len(raw), len(raw) // 40):
        flipped[at] ^= 0xFF
    (out / "material_flipped.h5").write_bytes(bytes(flipped))


def write_illuminants(out: Path) -> None:
    rows = "\n".join(f"{w},{1 + 0.001 * (w - 380)}" for w in range(380, 781, 5))
    cases = {
        "deep.json": DEEP,
        "list_of_text.json": json.dumps(["a", "b"]),
        "nan.csv": rows.replace("500,1.12", "500,nan"),
        "negative.csv": rows.replace("500,1.12", "500,-5"),
        "decreasing.csv": "\n".join(reversed(rows.splitlines())),
        "decimal_comma.csv": rows.replace(",", ";").replace(".", ","),
        "bom.csv": "\ufeff" + rows,
        "one_row.csv": "550,1\n",
        "garbage.csv": "\x00\x01binary\xff",
        "infrared.csv": "\n".join(f"{w},1" for w in range(1000, 1500, 5)),
        "huge_values.json": json.dumps({"wavelengths": [380, 780], "values": [1e308, 1e308]}),
    }
    for name, text in cases.items():
        (out / f"illuminant_{name}").write_bytes(text.encode("utf-8", "surrogatepass"))


def write_settings(out: Path) -> None:
    from app.core.settings import RenderSettings

    base = json.loads(RenderSettings(part=str(STEP)).to_json())

    def doc(**changes):
        d = json.loads(json.dumps(base))
        for key, value in changes.items():
            section, _, field = key.partition("__")
            if field:
                d[section][field] = value
            else:
                d[section] = value
        return json.dumps(d)

    cases = {
        "list": "[]", "string": '"x"', "null": "null", "deep": DEEP,
        "version_text": doc(version="3"), "version_null": doc(version=None), "version_99": doc(version=99),
        "camera_text": doc(view__camera="front"), "camera_list": doc(view__camera=[1, 2]),
        "camera_unknown": doc(view__camera={"eye": [1, 2, 3], "bogus": 1}),
        "camera_eye_text": doc(view__camera={"eye": "abc"}),
        "width_text": doc(view__width="160"), "width_huge": doc(view__width=10**9),
        "display_bogus": doc(display__method="bogus"),
        "material_map_missing_part": doc(scene__material_map={"no-such-part": "metal"}),
        "exposure_nan": doc(spectral__exposure=float("nan")).replace("NaN", "NaN"),
    }
    for name, text in cases.items():
        (out / f"settings_{name}.json").write_text(text)


def write_steps(out: Path) -> None:
    raw = STEP.read_bytes()
    point = raw.index(b"CARTESIAN_POINT")
    first = raw.index(b"(", raw.index(b"(", point) + 1) + 1
    comma = raw.index(b",", first)
    cases = {
        "overflow": raw[:first] + b"1.E+400" + raw[comma:],
        "long_digits": raw[:first] + b"1" * 400 + b"." + raw[comma:],
        "truncated": raw[: len(raw) // 2],
        "truncated_end_appended": raw[: len(raw) // 2].rsplit(b"\n", 1)[0]
        + b"\nENDSEC;\nEND-ISO-10303-21;\n",
        "comment_first": b"/* a legal comment */\n" + raw,
        "empty": b"",
        "not_step": b"hello\n",
    }
    for name, data in cases.items():
        (out / f"step_{name}.step").write_bytes(data)


def _raw_exr(path: Path, channels: dict, spectral: bool = False) -> None:
    """An EXR written with OpenEXR directly: our writers refuse non-finite images."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if spectral:
        header.update(spectralLayoutVersion="1.0", emissiveUnits="W.m^-2.sr^-1.nm^-1")
    with OpenEXR.File(header, {k: np.ascontiguousarray(v, np.float32) for k, v in channels.items()}) as f:
        f.write(str(path))


def write_environments(out: Path) -> None:
    from spectral.io.environment_maps import write_exr_rgb, write_rgbe
    from spectral.io.images import exr_channel_name

    sky = np.ones((16, 32, 3), np.float32)
    nan = sky.copy()
    nan[3, 4] = np.nan
    _raw_exr(out / "environment_nan.exr", {"RGB": nan})
    _raw_exr(out / "environment_negative.exr", {"RGB": -sky})
    _raw_exr(out / "environment_square.exr", {"RGB": np.ones((16, 16, 3))})
    _raw_exr(out / "environment_no_blue.exr", {"R": sky[..., 0], "G": sky[..., 1]})
    bands = {exr_channel_name(w): np.ones((16, 32)) for w in (450, 550, 650)}
    _raw_exr(out / "environment_spectral_one_band.exr", {exr_channel_name(550): np.ones((16, 32))}, True)
    bands[exr_channel_name(550)] = np.full((16, 32), np.inf)
    _raw_exr(out / "environment_spectral_inf.exr", bands, True)
    good = write_exr_rgb(out / "environment_truncated.exr", sky)
    good.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    hdr = write_rgbe(out / "environment_truncated.hdr", sky)
    hdr.write_bytes(hdr.read_bytes()[: hdr.stat().st_size // 2])
    (out / "environment_huge.hdr").write_bytes(
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 400000 +X 800000\n")
    (out / "environment_garbage.exr").write_bytes(b"\x76\x2f\x31\x01" + b"\xff" * 64)


def write_displays(out: Path) -> None:
    from spectral.display.profile import DisplayProfile, to_json

    base = to_json(DisplayProfile.load("six-primary"))

    def doc(**changes):
        d = json.loads(json.dumps(base))
        d.update(changes)
        return json.dumps(d)

    first = next(k for k, v in base.items() if isinstance(v, list))
    cases = {
        "list": "[]", "deep": DEEP, "null": "null",
        "primaries_text": doc(primaries="red"),
        "no_primaries": json.dumps({k: v for k, v in base.items() if k != "primaries"}),
        "first_list_nan": doc(**{first: [float("nan")] * 3}),
        "tone_bogus": doc(tone={"kind": "bogus"}),
    }
    for name, text in cases.items():
        (out / f"display_{name}.json").write_text(text)


def write_iges(out: Path) -> None:
    raw = IGES.read_bytes()
    lines = raw.splitlines(keepends=True)
    cases = {
        "truncated": raw[: len(raw) // 2],
        "no_terminate": b"".join(lines[:-1]),
        "section_short": b"".join(lines[:-3] + lines[-1:]),
        "empty": b"",
        "not_iges": b"hello\n",
    }
    for name, data in cases.items():
        (out / f"iges_{name}.igs").write_bytes(data)


def write_all(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_materials(out)
    write_illuminants(out)
    write_settings(out)
    write_steps(out)
    write_environments(out)
    write_displays(out)
    write_iges(out)


if __name__ == "__main__":
    write_all(Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "tests" / "data" / "fuzz"))
