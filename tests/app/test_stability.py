"""Stability table (issue 7, §4): each method × each failure case -> error, NaN/inf, pass.

Every row of :data:`TABLE` runs one method on one hostile input and returns a :class:`Row`:
its error figure (the unit is in ``what``), the count of non-finite outputs, whether the
method was rejected with a clear message, and the tolerance it must meet. A row passes
when the output is finite and within tolerance, or when the method refused the input with
a message naming the problem. ``spectracad bench`` writes the same table to
docs/bench/stability.md through :func:`table`.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import cad
import spectral
from spectral import colorimetry
from spectral.core.errors import SpectralError, SpectralWarning

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cad"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import stability_environment  # noqa: E402
import stability_grazing  # noqa: E402
import stability_terminator  # noqa: E402
from raycast_meshes import grid_plane, scaled, top_camera, uv_sphere  # noqa: E402

DEG = np.pi / 180.0
FLAT_TOL = 1e-6  # relative: same direction, different φ label (pole) / φ = 0 vs 2π
WRAP_TOL = 1e-3  # relative: φ = ±1e-6 rad across the seam
PEAK_OVERSHOOT = 1e-6  # interpolated peak may not exceed the largest table node (relative)
SIGNAL_TOL = 1e-9  # absolute: "zero" below the horizon
DE_STEP_TOL = 1.0  # ΔE00: a wavelength step is "enough" below this
DE_RECOMPOSE = 0.05  # ΔE00: six-primary signals recompose to the requested in-gamut colour
ACNE_TOL = 1e-3  # fraction of lit pixels wrongly shadowed at grazing light


@dataclass
class Row:
    case: str
    method: str
    error: float
    nonfinite: int
    tolerance: float
    what: str
    rejected: str = ""

    @property
    def passed(self) -> bool:
        if self.rejected:
            return True
        return self.nonfinite == 0 and bool(self.error <= self.tolerance)


def _nonfinite(a) -> int:
    return int((~np.isfinite(np.asarray(a, float))).sum())


def _run(case, method, fn, tolerance, what) -> Row:
    """Run ``fn() -> (error, output)``; a SpectralError / SpectralWarning counts as rejection."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", SpectralWarning)
            error, out = fn()
    except (SpectralError, SpectralWarning, cad.CADError) as exc:
        return Row(case, method, float("nan"), 0, tolerance, what, rejected=str(exc)[:120])
    return Row(case, method, float(error), _nonfinite(out), tolerance, what)


# ---------------------------------------------------------------------- BRDF tables
@lru_cache(maxsize=1)
def _satin():
    return spectral.load_material("red-satin")  # one load: interpolators are built once


def _peak(method):
    m = _satin()  # 20° grid: a mirror direction at 30° falls between nodes 20° and 40°
    c = m.evaluate(30 * DEG, 10 * DEG, 30 * DEG, 190 * DEG, method=method)
    node_max = float(np.max(m.signals))
    return max(0.0, float(np.max(c)) / node_max - 1.0), c


def _grazing(method):
    m = _satin()
    th = np.array([80.0, 85.0, 89.0, 89.99, 90.0, 95.0]) * DEG
    c = m.evaluate(th, 0.0, 30 * DEG, 180 * DEG, method=method)
    norms = np.linalg.norm(c, axis=-1)
    rising = np.maximum(np.diff(norms), 0.0).max() / norms[0]  # must fall towards 90°
    below = float(np.abs(c[th >= 90 * DEG]).max())
    return max(rising, below, float(-min(c.min(), 0.0))), c


def _pole(method):
    m = _satin()
    phis = np.linspace(0.0, 2 * np.pi, 13)
    c = m.evaluate(0.0, phis, 40 * DEG, 100 * DEG, method=method)  # θi = 0: φi is arbitrary
    return float(np.ptp(c, axis=0).max() / np.abs(c).max()), c


def _wrap(method):
    m = _satin()
    eps = 1e-6
    c = m.evaluate(40 * DEG, 0.3, 40 * DEG, np.array([-eps, eps, 2 * np.pi - eps, 2 * np.pi]),
                   method=method)
    return float(np.ptp(c, axis=0).max() / np.abs(c).max()), c


# ---------------------------------------------------------------------- estimation
def _white_error(G, H):
    """|G H 1 − 1|∞: how far the estimate of a flat white is from flat."""
    est = G @ (H @ np.ones(H.shape[1]))
    return float(np.abs(est - 1.0).max()), est


def _estimate(method, H, noise):
    G = spectral.estimation_matrix(method, H, prior="ohta", noise=noise,
                                   wavelengths=spectral.WAVELENGTHS)
    return _white_error(G, H)


def _few_bands(method):
    return _estimate(method, spectral.BandModel.gaussian_set(2).H, 1e-4)


def _overlapping(method):
    H = spectral.BandModel.default().H
    H = np.vstack([H[:4], H[3:4] * (1 + 1e-12), H[4:]])  # two identical rows: rank-deficient
    return _estimate(method, H, 0.0)


def _high_noise(method):
    err, est = _estimate(method, spectral.BandModel.default().H, 1.0)
    return err, est  # Wiener shrinks towards 0 under huge noise: error ≤ 1, never a blow-up


# ---------------------------------------------------------------------- wavelength grid
def _spiky(step):
    wl_ref, wl = spectral.make_grid(380, 780, 1.0), spectral.make_grid(380, 780, step)
    refl = spectral.reflectance_set("ohta", wl_ref)[:24]
    ref = colorimetry.reflectance_to_XYZ(refl, spectral.illuminant("FL11", wl_ref), wl_ref)
    idx = np.searchsorted(wl_ref, wl)
    XYZ = colorimetry.reflectance_to_XYZ(refl[:, idx], spectral.illuminant("FL11", wl), wl)
    white = colorimetry.illuminant_white_XYZ(spectral.illuminant("FL11", wl_ref), wl_ref)
    return float(colorimetry.delta_E00_XYZ(XYZ, ref, white).max()), XYZ


# ---------------------------------------------------------------------- display
def _profile():
    return spectral.DisplayProfile.load("six-primary")


def _hostile_XYZ() -> np.ndarray:
    """Spectral-locus colours (460/520/620 nm), then negative, huge, black and NaN XYZ."""
    wl = spectral.WAVELENGTHS
    rows = [int(np.flatnonzero(wl == nm)[0]) for nm in (460.0, 520.0, 620.0)]
    locus = 60 * colorimetry.cmfs(wl)[rows] / 0.5
    return np.vstack([locus, [[-5, -5, -5], [1e6, 1e6, 1e6], [0, 0, 0], [np.nan, 1, 1]]])


def _outside(sig, mask) -> float:
    """How far signals leave [0, 1], plus 1 if a locus colour was not flagged out of gamut."""
    sig = np.nan_to_num(np.asarray(sig, float), nan=2.0)  # a NaN signal counts as outside
    return float(np.maximum(sig - 1, 0).max() + np.maximum(-sig, 0).max()) + float(
        not mask[:3].all())


def _out_of_gamut(method):
    sig, mask = spectral.XYZ_to_display_signals(_hostile_XYZ(), _profile(), method,
                                                return_mask=True)
    return _outside(sig, mask), sig


def _out_of_gamut_rgb(space):
    rgb, mask = colorimetry.XYZ_to_RGB_display(_hostile_XYZ(), space)
    return _outside(rgb, mask), rgb


def _degenerate(method):
    p = _profile()
    P = p.primaries_XYZ()
    # on the shared faces of the pyramids: pairs of primaries, and a hair off them
    pairs = [0.4 * P[i] + 0.4 * P[(i + 1) % len(P)] for i in range(len(P))]
    t = np.vstack([pairs, np.array(pairs) * (1 + 1e-9), np.array(pairs) + 1e-7])
    t = t + p.black_XYZ()
    kw = {}
    if method == "spectral":  # the spectral method needs target spectra: recompose them
        v = spectral.signals_to_spectra(
            spectral.XYZ_to_display_signals(t, p, "matrix-switching"), p)
        kw["spectra"] = v
    sig = spectral.XYZ_to_display_signals(t, p, method, **kw)
    back = spectral.signals_to_XYZ(sig, p)
    white = p.black_XYZ() + p.primaries_XYZ().sum(axis=0)
    return float(colorimetry.delta_E00_XYZ(back, t, white).max()), sig


# ---------------------------------------------------------------------- geometry
def _coordinates(factor):
    mesh = scaled(uv_sphere(5.0), factor)
    cam = top_camera(distance=50.0 * factor, fov=15.0)
    gb = cad.raycast(mesh, cam, [cad.DirectionalLight(direction=(0.3, 0.2, -1.0))])
    frac = gb.hit.mean()
    expected = np.pi * 5.0**2 / ((2 * 50 * np.tan(7.5 * DEG)) ** 2 * 64 / 48)
    out = np.concatenate([gb.theta_o[gb.hit], gb.theta_i[0][gb.hit]])
    return abs(frac / expected - 1.0), out


def _reversed_open():
    mesh = grid_plane(10.0, n=4)
    mesh = cad.Mesh(mesh.vertices, mesh.triangles[:, ::-1].copy(), -mesh.normals, mesh.uv,
                    mesh.tangents, mesh.part_ids, mesh.face_ids, mesh.part_names)
    gb = cad.raycast(mesh, top_camera(distance=30.0, fov=10.0),
                     [cad.DirectionalLight(direction=(0.2, 0.1, -1.0))])
    lit = gb.visibility[0][gb.hit]
    # one open, reversed sheet seen from its back: the frame flips to face the viewer
    return float((gb.theta_o[gb.hit] >= np.pi / 2).mean() + (1.0 - lit.mean())), gb.theta_o


def _grazing_light():
    mesh = grid_plane(10.0, n=16)
    # 88° incidence: the shadow ray starts almost in the plane
    light = cad.DirectionalLight(direction=(np.cos(2 * DEG), 0.0, -np.sin(2 * DEG)))
    gb = cad.raycast(mesh, top_camera(distance=30.0, fov=10.0), [light])
    return float(1.0 - gb.visibility[0][gb.hit].mean()), gb.theta_i


# ---------------------------------------------------------------------- booth lights (issue 12)
AREA_PASSES = 256  # one area-light sample per pass, as the pipeline's passes take them


def _plane_irradiance(light, passes: int = AREA_PASSES) -> tuple[float, np.ndarray]:
    """Mean over passes of a plane's irradiance (visibility · light_scale · cos θi) at its centre pixels."""
    mesh = grid_plane(10.0, n=8)
    cam = top_camera(distance=30.0, fov=2.0, w=8, h=8)
    total, outs = 0.0, []
    for p in range(passes):
        gb = cad.raycast(mesh, cam, list(light.samples(1, start=p)))
        e = gb.visibility[0] * gb.light_scale[0] * np.cos(gb.theta_i[0])
        total += float(e[gb.hit].mean())
        outs.append(e[gb.hit])
    return total / passes, np.concatenate(outs)


def _tiny_light():
    """A 1 µm² rectangle of radiance L·1e6 /µm²: the point light of intensity L·A it tends to."""
    side = 1e-3  # mm
    area_m2 = (side * 1e-3) ** 2
    rect = cad.RectLight(center=(0.0, 0.0, 1000.0), u=(0.0, side, 0.0), v=(side, 0.0, 0.0),
                         radiance=1.0 / area_m2)
    e, out = _plane_irradiance(rect, passes=4)
    point = 1.0 / 1.0**2  # intensity 1 at 1 m, normal incidence, emitter facing the plane
    return abs(e / point - 1.0), out


def _large_light(side: float, height: float):
    """A ``side`` mm square ``height`` mm above the plane against its exact irradiance."""
    from app.core.booths import rect_irradiance_factor

    rect = cad.RectLight(center=(0.0, 0.0, height), u=(0.0, side, 0.0), v=(side, 0.0, 0.0), radiance=1.0)
    e, out = _plane_irradiance(rect)
    return abs(e / rect_irradiance_factor(side, side, height) - 1.0), out


def _large_light_mis(side: float, height: float):
    """The same light through the pipeline with MIS (light + BRDF samples), on a white plate."""
    import tempfile

    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools

    from app.core.booths import rect_irradiance_factor
    from app.core.pipeline import Pipeline
    from app.core.settings import CameraSpec, LightSpec
    from app.core.stages import floor_material

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plate.brep"
        BRepTools.Write_s(BRepPrimAPI_MakeBox(100.0, 100.0, 2.0).Shape(), str(path))
        grey = floor_material(Pipeline.from_file(path, size=(4, 4)).band_model(), 1.0)
        spectral.register_material("stability-white", grey)
        p = Pipeline.from_file(path, size=(9, 9), material="stability-white", spp=AREA_PASSES,
                               sampling="mis")
        p.update(lights=(LightSpec("rect", (50.0, 50.0, 2.0 + height), 1.0, "key", u=(0.0, side, 0.0),
                                   v=(side, 0.0, 0.0)),), camera=CameraSpec(view="top"))
        frame = p.render()
    Y = frame.XYZ[..., 1][frame.hit]
    E = np.mean([p.probe(x, y)["XYZ"][1] for x in range(2, 7) for y in range(2, 7)]) / 100.0
    return abs(E / rect_irradiance_factor(side, side, height) - 1.0), Y


def _contact():
    """A sphere resting on the floor under an overhead light: no light under it, no acne beside it."""
    r = 5.0
    mesh = cad.with_floor(uv_sphere(r, centre=(0.0, 0.0, r)), ("ball",), size_factor=3.0)[0]
    cam = top_camera(distance=200.0, fov=8.0, w=96, h=96)
    gb = cad.raycast(mesh, cam, [cad.DirectionalLight(direction=(0.0, 0.0, -1.0))])
    floor = gb.part_id == gb.part_names.index("floor")
    xy = gb.position[..., :2]
    d = np.hypot(xy[..., 0], xy[..., 1])
    vis = gb.visibility[0]
    leak = float(vis[floor & (d < 0.9 * r)].sum())  # floor pixels seen under the ball: none should be lit
    acne = float((vis[floor & (d > 1.1 * r)] < 1).mean())  # shadowed floor beyond the shadow disk
    return leak + acne, vis[floor]


def _light_rows():
    yield "tiny bright light (near a delta)", "RectLight 1 µm", _tiny_light, 1e-3, \
        "irradiance vs the point light it tends to (relative)"
    yield "very large soft light", f"RectLight 2 m at 0.5 m, {AREA_PASSES} passes", \
        lambda: _large_light(2000.0, 500.0), 0.02, "irradiance vs the exact rectangle (relative)"
    yield "light filling the hemisphere", f"RectLight 1 km at 50 mm, {AREA_PASSES} passes", \
        lambda: _large_light(1e6, 50.0), 0.02, "irradiance vs the exact rectangle (relative)"
    yield "light filling the hemisphere", f"RectLight 1 km at 50 mm, MIS, {AREA_PASSES} passes", \
        lambda: _large_light_mis(1e6, 50.0), 0.02, "irradiance vs the exact rectangle (relative)"
    yield "part touching the floor", "raycast", _contact, 0.0, \
        "lit floor pixels under the ball + shadowed fraction beyond its shadow"


# ---------------------------------------------------------------------- the table
def _interp_rows():
    for method in spectral.INTERPOLATORS:
        yield "specular peak between grid nodes", method, lambda m=method: _peak(m), \
            PEAK_OVERSHOOT, "overshoot above the largest table node (relative)"
        yield "grazing beyond the measured θ", method, lambda m=method: _grazing(m), \
            FLAT_TOL, "rise towards 90° / value at θ ≥ 90° / negativity"
        yield "pole θi = 0", method, lambda m=method: _pole(m), FLAT_TOL, \
            "spread over φi (relative)"
        yield "φ wrap-around", method, lambda m=method: _wrap(m), WRAP_TOL, \
            "jump across φ = 0 (relative)"


def _estimator_rows():
    for method in spectral.ESTIMATORS:
        yield "two bands", method, lambda m=method: _few_bands(m), 1.0, "|G H 1 − 1|∞"
        yield "overlapping bands, rank-deficient H", method, lambda m=method: _overlapping(m), \
            1.0, "|G H 1 − 1|∞"
        yield "camera noise variance 1.0", method, lambda m=method: _high_noise(m), 1.0, \
            "|G H 1 − 1|∞"


def _other_rows():
    for step in (1.0, 5.0):
        yield "FL11 on a coarse grid", f"{step:g} nm", lambda s=step: _spiky(s), DE_STEP_TOL, \
            "max ΔE00 vs 1 nm, 24 Ohta reflectances"
    for space in ("sRGB", "Display P3"):
        yield "out-of-gamut colours", f"{space} monitor", lambda s=space: _out_of_gamut_rgb(s), \
            0.0, "signal outside [0, 1] + missed gamut warnings"
    for method in spectral.DISPLAY_METHODS:
        yield "out-of-gamut colours", method, lambda m=method: _out_of_gamut(m), 0.0, \
            "signal outside [0, 1] + missed gamut warnings"
        yield "near-degenerate six-primary pyramids", method, lambda m=method: _degenerate(m), \
            DE_RECOMPOSE, "max ΔE00 of the recomposed colour"
    for factor in (1e4, 1e-3):
        yield "huge and tiny coordinates", f"raycast ×{factor:g}", \
            lambda f=factor: _coordinates(f), 0.05, "hit fraction vs projected area (relative)"
    yield "reversed and open faces", "raycast", _reversed_open, 0.0, "back-facing θo or shadowed"
    yield "shadow rays at 88° incidence", "raycast", _grazing_light, ACNE_TOL, \
        "fraction of lit pixels self-shadowed"


def cases() -> list[tuple]:
    return [*_interp_rows(), *stability_grazing.rows(), *_estimator_rows(), *_other_rows(),
            *_light_rows(), *stability_environment.rows(), *stability_terminator.rows()]


def table() -> list[Row]:
    """Run every case: the rows of the stability table."""
    return [_run(case, method, fn, tol, what) for case, method, fn, tol, what in cases()]


def table_markdown(rows: list[Row]) -> str:
    head = "| case | method | error | NaN/inf | tolerance | result |\n|---|---|---|---|---|---|\n"
    body = "".join(
        f"| {r.case} | {r.method} | {r.error:.3g} ({r.what}) | {r.nonfinite} | {r.tolerance:g} | "
        f"{'rejected: ' + r.rejected if r.rejected else ('pass' if r.passed else 'FAIL')} |\n"
        for r in rows)
    return head + body


#: Rows that fail their tolerance today (the table shows FAIL; strict: fixing one fails here).
KNOWN_FAILURES = {
    ("light filling the hemisphere", f"RectLight 1 km at 50 mm, {AREA_PASSES} passes"):
        "light samples alone: an area light is sampled uniformly over its area, so almost every "
        "sample of a huge, close light is far away and at grazing angles; MIS (the next row, and "
        "the default for such a light) handles it",
}


#: cases that render through the pipeline (hundreds of passes)
SLOW_CASES = {case for case, *_ in stability_environment.rows()}


def _param(case, method, fn, tol, what):
    reason = KNOWN_FAILURES.get((case, method))
    marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
    marks += [pytest.mark.slow] if case in SLOW_CASES else []
    return pytest.param(case, method, fn, tol, what, marks=marks, id=f"{case}-{method}")


CASES = cases()


@pytest.mark.parametrize("case, method, fn, tol, what", [_param(*c) for c in CASES])
def test_stability(case, method, fn, tol, what):
    row = _run(case, method, fn, tol, what)
    assert row.passed, f"{case} / {method}: {row.what} = {row.error:.3g} > {tol:g}, " \
                       f"{row.nonfinite} non-finite"


def test_fl11_on_a_20_nm_grid_is_beyond_tolerance():
    # the limit the wavelength-step chart shows: a 20 nm grid misses FL11's lines
    assert _spiky(20.0)[0] > DE_STEP_TOL


def test_a_rejection_counts_as_pass_only_with_a_message():
    assert Row("c", "m", float("nan"), 0, 1.0, "x", rejected="H is rank-deficient").passed
    assert not Row("c", "m", float("nan"), 0, 1.0, "x").passed
    assert not Row("c", "m", 0.0, 3, 1.0, "x").passed
