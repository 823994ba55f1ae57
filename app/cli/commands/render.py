"""``spectracad render PART``: headless spectral render of a CAD part to images."""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from app.cli import values as V
from app.core.settings import CameraSpec, LightSpec, RenderSettings
from app.core.settings_fields import LIGHT_SAMPLING, MAX_BOUNCE_SAMPLES, MAX_SPP, wavelength_step


def register(sub) -> None:
    p = sub.add_parser("render", help="render a CAD part headless", description=__doc__)
    p.add_argument("part", nargs="?", help="STEP/IGES/BREP file or cadquery script (.py)")
    p.add_argument("--out", default="out/render.png", help="sRGB PNG (default: %(default)s)")
    p.add_argument("--settings", help="view settings JSON (as exported by the GUI); flags override")
    p.add_argument("--width", type=V.pixels)
    p.add_argument("--height", type=V.pixels)
    p.add_argument("--view", help="iso, front, back, left, right, top, bottom")
    p.add_argument("--camera", help="eye,target,up,fov: 10 numbers ex,ey,ez,tx,ty,tz,ux,uy,uz,fov")
    p.add_argument("--light", action="append", metavar="DIRECTION",
                   help="x,y,z direction the light travels; 'point:x,y,z' for a point light; "
                        "append '@intensity'; repeatable")
    p.add_argument("--environment", metavar="FILE",
                   help="lat-long HDR environment (.exr, .hdr: RGB, groups env:R, env:G, env:B; or a "
                        "spectral .exr, Fichet et al. 2021 layout, split into K <= 8 components "
                        "env:S0 ..); "
                        "added to --light's or the settings' lights (alone without them)")
    p.add_argument("--environment-rotation", type=V.finite_float, default=0.0, metavar="DEG",
                   help="rotation of the environment about +z (default: %(default)s)")
    p.add_argument("--environment-intensity", type=V.float_in(0, 1e12), default=1.0, metavar="FACTOR",
                   help="factor on the environment's radiance (default: %(default)s)")
    p.add_argument("--material", help="bundled material name or .h5 file (spectracad materials)")
    p.add_argument("--material-map", action="append", default=[], metavar="PART=MATERIAL")
    p.add_argument("--illuminant", help="e.g. D65, A, FL11, blackbody:3200, D:5000, file.csv")
    p.add_argument("--prior", help="prior of the estimation (e.g. ohta, markov:0.98; sample: the "
                                   "materials' own spectra, spectracad sample-prior)")
    p.add_argument("--estimator", help="wiener (default), pinv, tikhonov, pca, colour_fit")
    p.add_argument("--exposure", type=V.positive_float)
    p.add_argument("--wavelength-step", type=_wavelength_step, metavar="NM",
                   help="render grid step: 1, 5 (default), 10 or 20 nm")
    p.add_argument("--display", help="sRGB, P3, six-primary or a display profile JSON")
    p.add_argument("--display-method", help="spectral, matrix-switching or lut")
    p.add_argument("--shading", choices=["spectral", "lambert"], default="spectral",
                   help="lambert: geometry check (normals and shadows), no materials")
    p.add_argument("--gbuffer-out", help="write the G-buffer arrays (.npz)")
    p.add_argument("--bands-out", help="band images, 32-bit float TIFF")
    p.add_argument("--spectral-out", help="spectral radiance, OpenEXR (Fichet et al. 2021 layout)")
    p.add_argument("--spectral-groups", action="store_true",
                   help="with --spectral-out: also every light group's band images, G, SPDs, factors "
                        "and exposure, to relight outside (docs/formats.md)")
    p.add_argument("--signals-out", help="display signals, 16-bit TIFF (six-primary: 6 samples)")
    p.add_argument("--json", help="run report: timings (ms), triangle and ray counts")
    p.add_argument("--booth", help="light the part in a viewing booth: " + ", ".join(_booth_names()))
    p.add_argument("--group", action="append", default=[], metavar="NAME=on|off|FACTOR",
                   help="switch light groups (booth tubes) on or off, or scale them; comma lists "
                        "or repeated (a relight: no ray casting)")
    p.add_argument("--spp", type=V.int_in(1, MAX_SPP),
                   help="samples per pixel (passes: anti-aliasing, soft shadows)")
    p.add_argument("--sampling", choices=list(LIGHT_SAMPLING),
                   help="area and environment lights: mis (light + BRDF samples), light samples "
                        "only, or auto (the default: mis for an area light wider than twice its "
                        "distance to the part)")
    p.add_argument("--floor", action=argparse.BooleanOptionalAction, default=None,
                   help="a grey floor under the part (booths have one)")
    p.add_argument("--walls", action=argparse.BooleanOptionalAction, default=None,
                   help="back and side walls on the floor's edges, open towards -y (with --floor)")
    p.add_argument("--bounce", action=argparse.BooleanOptionalAction, default=None,
                   help="one bounce of light off the floor and walls (with --floor; costs rays)")
    p.add_argument("--terminator", action=argparse.BooleanOptionalAction, default=None,
                   help="shadow rays from the smooth surface the normals imply (default on; "
                        "--no-terminator: from the flat triangles, a jagged terminator)")
    p.add_argument("--bounce-samples", type=V.int_in(1, MAX_BOUNCE_SAMPLES), metavar="N",
                   help="floor/wall points per pass of the bounce (default 1)")
    p.add_argument("--quality", choices=["manual", "auto"], default="manual",
                   help="auto: cheapest settings meeting --target-de (app.core.quality); "
                        "--spp and --wavelength-step given here are kept, not chosen")
    p.add_argument("--target-de", type=V.positive_float, default=1.0, help="ΔE00 budget of --quality auto")
    p.add_argument("--max-memory-gb", type=V.positive_float, metavar="GB",
                   help="refuse a render estimated above this (default: 80%% of the memory "
                        "available now; app.core.render_memory)")
    p.add_argument("--cad-timeout", type=V.positive_float, metavar="S",
                   help="wall-time limit of reading the CAD file (default 120 s, or "
                        "SPECTRACAD_CAD_TIMEOUT_S); memory: SPECTRACAD_CAD_MEMORY_GB")
    p.add_argument("--allow-scripts", action="store_true", help="allow cadquery .py scripts (runs code)")
    p.add_argument("--allow-partial", action="store_true",
                   help="read a STEP/IGES file that looks truncated or damaged for what is there")
    p.set_defaults(func=run)


def _wavelength_step(text: str) -> float:
    """--wavelength-step through the settings schema's parser (one list of allowed steps)."""
    try:
        return wavelength_step(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != n:
        raise ValueError(f"{what}: expected {n} comma-separated numbers, got {text!r}")
    return vals


def parse_light(text: str) -> LightSpec:
    kind, _, rest = text.rpartition(":") if text.startswith("point:") else ("directional", "", text)
    vec, _, inten = rest.partition("@")
    return LightSpec(kind=kind or "directional", vector=_floats(vec, 3, "--light"),
                     intensity=float(inten) if inten else 1.0)


def settings_from_args(args) -> RenderSettings:
    s = RenderSettings.from_json(args.settings) if args.settings else RenderSettings()
    changes = {k: getattr(args, k) for k in ("width", "height", "material", "illuminant", "prior",
                                             "estimator", "exposure", "display", "wavelength_step", "spp",
                                             "floor", "sampling", "walls", "bounce", "bounce_samples",
                                             "terminator")
               if getattr(args, k, None) is not None}
    if args.part:
        changes["part"] = args.part
    if args.display_method:
        changes["display_method"] = args.display_method
    if args.material_map:
        pairs = [m.split("=", 1) for m in args.material_map]
        if any(len(p) != 2 for p in pairs):
            raise ValueError("--material-map takes PART=MATERIAL")
        changes["material_map"] = {**s.material_map, **dict(pairs)}
    if args.view:
        changes["camera"] = CameraSpec(view=args.view, fov_deg=s.camera.fov_deg)
    if args.camera:
        v = _floats(args.camera, 10, "--camera")
        changes["camera"] = CameraSpec(view="custom", eye=v[0:3], target=v[3:6], up=v[6:9], fov_deg=v[9])
    if args.light:
        changes["lights"] = tuple(parse_light(t) for t in args.light)
    if getattr(args, "environment", None):
        base = changes.get("lights", s.lights.sources if args.settings else ())
        changes["lights"] = (*base, LightSpec(kind="environment", file=args.environment,
                                              rotation_deg=args.environment_rotation,
                                              intensity=args.environment_intensity, group="env"))
    s = s.with_(**changes)
    if not s.part:
        raise ValueError("no part given (PART argument or 'part' in --settings)")
    return s


def run(args) -> int:
    from app.core import outputs
    from app.core.pipeline import Pipeline

    settings = settings_from_args(args)
    if args.cad_timeout is not None:  # cad.guard reads it at each translation
        from cad.guard import TIMEOUT_ENV

        os.environ[TIMEOUT_ENV] = repr(args.cad_timeout)
    check_memory(settings, args)
    t0 = time.perf_counter()
    pipe = Pipeline.from_settings(settings, allow_scripts=args.allow_scripts,
                                  allow_partial=args.allow_partial)
    load_ms = (time.perf_counter() - t0) * 1e3
    _light_booth(pipe, args)
    check_memory(pipe.settings, args)  # a booth brings its lights
    choice = _auto_quality(pipe, args) if args.quality == "auto" else None
    if args.shading == "lambert":
        report = outputs.render_lambert(pipe, args.out)
    else:
        report = outputs.render_and_write(pipe, args)
    report["timings_ms"] = {"load": round(load_ms, 2), **report["timings_ms"]}
    if choice is not None:
        report["quality"] = choice.to_dict()
    report["wavelength_step_nm"] = pipe.settings.wavelength_step
    outputs.print_report(report, args.out)
    if args.gbuffer_out:
        pipe.gbuffer().save_npz(args.gbuffer_out)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2, default=float) + "\n")
    return 0


def check_memory(settings, args) -> None:
    """Refuse a render (and its spectral export) estimated above --max-memory-gb."""
    from app.core.render_memory import check_render_memory
    from spectral import WAVELENGTHS

    span = float(WAVELENGTHS[-1] - WAVELENGTHS[0])
    samples = round(span / settings.wavelength_step) + 1 if getattr(args, "spectral_out", None) else 0
    limit = getattr(args, "max_memory_gb", None)
    check_render_memory(settings, limit_bytes=None if limit is None else int(limit * 2**30),
                        n_wavelengths=samples)


def _booth_names() -> list[str]:
    from app.core.booths import booth_names

    return booth_names()


def parse_groups(texts: list[str]) -> dict:
    """``["TL84=on,D65=off", "A=0.5"]`` -> {"TL84": "on", "D65": "off", "A": "0.5"}."""
    out = {}
    for item in (part for text in texts for part in text.split(",") if part):
        name, sep, state = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--group: expected NAME=on|off|FACTOR, got {item!r}")
        out[name.strip()] = state.strip()
    return out


def _light_booth(pipe, args) -> None:
    """--booth (needs the part's bounds, so after loading) then --group switches; flags win."""
    from app.core import booths

    s = pipe.settings
    if getattr(args, "booth", None):
        s = booths.apply_booth(s, args.booth, pipe.scene.bounds)
        scene_flags = {k: getattr(args, k, None) for k in ("floor", "walls", "bounce", "bounce_samples")}
        s = s.with_(**{k: v for k, v in scene_flags.items() if v is not None})
        if args.exposure is not None:
            s = s.with_(exposure=args.exposure)
    if getattr(args, "group", None):
        groups = None if s.lights.sources != pipe.settings.lights.sources else pipe.light_groups()
        s = booths.switch_groups(s, parse_groups(args.group), groups)
    if s is not pipe.settings:
        pipe.update(s)


#: auto-quality knobs with a flag of their own: given on the command line, the flag wins
EXPLICIT_KNOBS = ("spp", "wavelength_step", "terminator")


def _auto_quality(pipe, args):
    """--quality auto: choose, print why and apply; a knob whose flag was given keeps its value."""
    from app.core import quality

    keep = tuple(k for k in EXPLICIT_KNOBS if getattr(args, k, None) is not None)
    choice = quality.choose(pipe, args.target_de, keep=keep)
    pipe.update(choice.apply(pipe.settings))
    print("quality auto: " + "\n  ".join(choice.reasons))
    return choice
