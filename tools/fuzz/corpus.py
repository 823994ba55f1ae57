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


def write_all(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_materials(out)
    write_illuminants(out)
    write_settings(out)
    write_steps(out)


if __name__ == "__main__":
    write_all(Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "tests" / "data" / "fuzz"))
