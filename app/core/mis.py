"""Multiple importance sampling of the sampled lights: light samples plus one BRDF sample per pixel.

Every pass estimates each sampled emitter's contribution (area lights and environment
components, :data:`cad.SAMPLED_LIGHTS`) twice and combines the two with the balance
heuristic (Veach 1997, §9.2):

* its light sample of the pass, ray cast by :func:`cad.raycast` as a point-like light,
  weighted by w_l = p_l / (p_l + p_b);
* one direction per pixel drawn from the pixel's material (:class:`spectral.render.
  brdf_sampling.BRDFSampler`, density p_b), traced against the mesh
  (:func:`cad.rays.trace_distance`); if it meets the emitter (an area light in front of
  the nearest triangle, or the environment where it escapes) it adds L / p_b · w_b with
  w_b = p_b / (p_l + p_b).

Both densities are per unit solid angle, both evaluated at the same direction by the
same functions, so w_l + w_b = 1 for every direction and the sum is unbiased. Emitters do
not occlude each other (a light sample's shadow ray sees only the mesh; so does the BRDF
ray), so each emitter's estimate is independent of the others.

The BRDF direction is the same for every light group, so the material is evaluated once
per pixel (one extra layer, ``BRDF_GROUP``) and each group's band image gets that signal
times its own scalar weight Σ_j L_j,k / (p_b + p_l,j): the light groups still relight
exactly. The uniforms of pass p are point p of a scrambled 2-D Halton sequence with a
per-pixel Cranley–Patterson rotation, both seeded: a pass is the same in every process.

References
----------
Veach, E., Guibas, L. J. (1995). Optimally combining sampling techniques for Monte Carlo
rendering. SIGGRAPH '95, 419–428.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.stats import qmc

import cad
from cad.rays import trace_distance

#: light-group name of the BRDF-sampled layer (never a user group: ':' would be one)
BRDF_GROUP = "\x00brdf"
#: seeds of the pass sequence and of the per-pixel rotation
PASS_SEED, PIXEL_SEED = 2024, 7


def pass_uniforms(shape: tuple[int, int], p: int, rotation: np.ndarray | None = None) -> np.ndarray:
    """(H·W, 2) uniforms of pass ``p``: Halton point p (seeded) shifted by each pixel's rotation."""
    engine = qmc.Halton(d=2, scramble=True, seed=PASS_SEED)
    if p:
        engine.fast_forward(int(p))
    point = engine.random(1)[0]
    rot = pixel_rotation(shape) if rotation is None else rotation
    return np.mod(rot + point, 1.0)


def pixel_rotation(shape: tuple[int, int]) -> np.ndarray:
    """(H·W, 2) seeded Cranley–Patterson shifts, one per pixel (callers keep them per shape)."""
    return np.random.default_rng(PIXEL_SEED).random((int(shape[0]) * int(shape[1]), 2))


def layer_sources(lights) -> list:
    """For each point-like light of a pass (:func:`app.core.stages.pass_lights`), the
    sampled light it came from (None for directional and point lights)."""
    out = []
    for light in lights:
        if isinstance(light, cad.EnvironmentLight):
            out += [light] * len(light.groups)
        else:
            out.append(light if isinstance(light, cad.SAMPLED_LIGHTS) else None)
    return out


def shape_key(light) -> tuple:
    """What an area light's samples and intersections depend on (not its radiance or group)."""
    return (type(light), light.center, getattr(light, "u", None), getattr(light, "v", None),
            getattr(light, "radius", None))


def has_sampled(lights) -> bool:
    return any(isinstance(light, cad.SAMPLED_LIGHTS) for light in lights)


#: "auto" uses MIS for an area light whose size is this many times its distance to the part
WIDE_RATIO = 2.0


def wants_mis(lights, bounds) -> bool:
    """The "auto" rule: MIS for a *wide* area light, light samples otherwise.

    Sampling an area light uniformly over its area is good while the light is small or far
    (the density r² / (A cos θe) varies little across it) and fails for a light that fills
    the part's sky: nearly all samples fall far away at grazing angles. A light counts as
    wide when its largest extent (a rectangle's longer edge, a sphere's diameter) exceeds
    :data:`WIDE_RATIO` times the distance from its centre to the centre of ``bounds``.
    The rule follows the bench (``python -m bench.mis``, demo part, 200 × 150, one run):
    to mean ΔE00 ≤ 1 a booth's diffuser (ratio 1.2) takes 3.8 s with light samples and
    4.6 s with MIS, the studio environment 6.2 s and 10.0 s (MIS is 1.7–1.9× the time per
    pass, and the environment's importance sampling already follows the map), a panel of
    ratio 25 never gets there with light samples (ΔE00 9.3 after 256 passes) and takes 5.2 s
    with MIS. ``quality.sampling = "mis"`` forces it (glossy parts under an environment end
    slightly lower with it at equal passes: ΔE00 2.44 against 2.55 after 256).
    """
    lo, hi = (np.asarray(b, float).ravel() for b in bounds)
    centre = (lo + hi) / 2.0
    for light in lights:
        if isinstance(light, cad.RectLight):
            extent = max(np.linalg.norm(light.u), np.linalg.norm(light.v))
        elif isinstance(light, cad.SphereLight):
            extent = 2.0 * light.radius
        else:
            continue
        if extent > WIDE_RATIO * np.linalg.norm(np.asarray(light.center) - centre):
            return True
    return False


# ---------------------------------------------------------------------- densities
def brdf_pdf(samplers: list, part_id, theta_o, phi_o, theta_i, phi_i) -> np.ndarray:
    """p_b (n,) of directions (θi, φi) at pixels of ``part_id`` (n,): each part's sampler."""
    out = np.zeros(np.shape(part_id))
    for part in np.unique(part_id):
        sel = part_id == part
        out[sel] = samplers[part].pdf(theta_o[sel], phi_o[sel], theta_i[sel], phi_i[sel])
    return out


def light_pdf(source, sample, light_scale) -> np.ndarray:
    """p_l (sr⁻¹) of a pass's light sample at pixels whose ``light_scale`` it has.

    An area-light patch of intensity L·A (one sample) has light_scale = L A cos θe / r²,
    so p_l = r² / (A cos θe) = L / light_scale; an environment sample's is its map density.
    """
    if isinstance(source, cad.EnvironmentLight):
        omega = -np.asarray(sample.direction, float)[None, :]
        return np.broadcast_to(source.pdf(omega), np.shape(light_scale))
    s = np.asarray(light_scale, float)
    return np.divide(source.radiance, s, out=np.zeros_like(s), where=s > 0)


def balance(p_this, p_other) -> np.ndarray:
    """The balance heuristic's weight of the technique with density ``p_this``."""
    p, q = np.asarray(p_this, float), np.asarray(p_other, float)
    total = p + q
    return np.divide(p, total, out=np.zeros_like(total), where=total > 0)


# ---------------------------------------------------------------------- light samples
def reweighted(gb, lights, samples, samplers: list):
    """The pass's G-buffer with every sampled light's layer scaled by its MIS weight w_l.

    ``lights``: the scene's lights; ``samples``: the pass's point-like lights (the G-buffer's
    layers, :func:`app.core.stages.pass_lights`); ``samplers``: one per part id.
    """
    sources = layer_sources(lights)
    scale = gb.light_scale.copy()  # the cached first-pass G-buffer is not changed
    part = gb.part_id.ravel()
    weights: dict = {}  # a booth's tubes share one diffuser, an environment's components one ω
    for layer, (source, sample) in enumerate(zip(sources, samples, strict=True)):
        if source is None:
            continue
        key = id(source) if isinstance(source, cad.EnvironmentLight) else shape_key(source)
        if key not in weights:
            lit = np.flatnonzero((gb.visibility[layer] > 0).ravel() & gb.hit.ravel())
            p_b = brdf_pdf(samplers, part[lit], gb.theta_o.ravel()[lit], gb.phi_o.ravel()[lit],
                           gb.theta_i[layer].ravel()[lit], gb.phi_i[layer].ravel()[lit])
            p_l = light_pdf(source, sample, scale[layer].reshape(-1)[lit])
            weights[key] = (lit, balance(p_l, p_b).astype(np.float32))
        lit, w = weights[key]
        s = scale[layer].reshape(-1)
        s[lit] *= w
    return replace(gb, light_scale=scale)


# ---------------------------------------------------------------------- BRDF samples
def brdf_directions(gb, samplers: list, u: np.ndarray):
    """One direction per hit pixel: flat indices, local (θi, φi), p_b and world ω (n, 3)."""
    idx = np.flatnonzero(gb.hit.ravel())
    part = gb.part_id.ravel()[idx]
    to, po = gb.theta_o.ravel()[idx].astype(float), gb.phi_o.ravel()[idx].astype(float)
    ti, pi, pdf = np.zeros(idx.size), np.zeros(idx.size), np.zeros(idx.size)
    for p in np.unique(part):
        sel = part == p
        ti[sel], pi[sel], pdf[sel] = samplers[p].sample(to[sel], po[sel], u[idx[sel]])
    frame = [np.asarray(a.reshape(-1, 3)[idx], float)
             for a in (gb.tangent, gb.bitangent, gb.shading_normal)]
    st = np.sin(ti)[:, None]
    omega = st * np.cos(pi)[:, None] * frame[0] + st * np.sin(pi)[:, None] * frame[1] \
        + np.cos(ti)[:, None] * frame[2]
    omega /= np.linalg.norm(omega, axis=1, keepdims=True)
    return idx, ti, pi, pdf, omega


def brdf_weights(sampled, origins, omega, t_scene, p_b) -> dict:
    """Group -> (n,) weight Σ_j L_j / (p_b + p_l,j) of the emitters each BRDF ray meets."""
    weights: dict = {}
    escaped = ~np.isfinite(t_scene)
    met_by: dict = {}  # a booth's tubes share one diffuser: intersect each shape once
    for light in sampled:
        if isinstance(light, cad.EnvironmentLight):
            e, p_l = light.lookup(omega)
            denom = p_b + p_l
            for k, group in enumerate(light.groups):
                w = np.divide(e[:, k], denom, out=np.zeros_like(denom), where=escaped & (denom > 0))
                weights[group] = weights.get(group, 0.0) + w
            continue
        shape = shape_key(light)
        if shape not in met_by:
            t, cos_e = light.intersect(origins, omega)
            met_by[shape] = (t < t_scene, light.pdf(t, cos_e))
        met, p_l = met_by[shape]
        denom = p_b + p_l
        w = np.divide(light.radiance, denom, out=np.zeros_like(denom), where=met & (denom > 0))
        weights[light.group] = weights.get(light.group, 0.0) + w
    return weights


def brdf_layer(gb, lights, samplers: list, tracer, u: np.ndarray):
    """(one-layer G-buffer of the BRDF directions, group -> (H, W) float32 weights)."""
    idx, ti, pi, p_b, omega = brdf_directions(gb, samplers, u)
    origins = gb.position.reshape(-1, 3)[idx].astype(float)
    normals = gb.geometric_normal.reshape(-1, 3)[idx]
    t_scene = trace_distance(tracer, origins, normals, omega)
    sampled = [light for light in lights if isinstance(light, cad.SAMPLED_LIGHTS)]
    weights = brdf_weights(sampled, origins, omega, t_scene, p_b)
    shape = gb.shape
    any_light = np.zeros(idx.size, bool)
    images = {}
    for group, w in weights.items():
        img = np.zeros(shape[0] * shape[1], np.float32)
        img[idx] = w
        any_light |= np.asarray(w) > 0
        images[group] = img.reshape(shape)
    layer = {name: np.zeros((1,) + shape, np.float32) for name in ("theta_i", "phi_i", "visibility")}
    layer["theta_i"].reshape(-1)[idx], layer["phi_i"].reshape(-1)[idx] = ti, pi
    layer["visibility"].reshape(-1)[idx] = any_light
    one = replace(gb, light_scale=np.ones((1,) + shape, np.float32), light_groups=(BRDF_GROUP,),
                  **layer)
    return one, images


def shade_pass(gb, lights, samples, samplers: list, shade, tracer, u: np.ndarray) -> dict:
    """Band images per group of one pass with MIS: ``shade(gbuffer) -> {group: (H, W, N)}``.

    ``lights``: the scene's; ``samples``: the pass's point-like lights (``gb``'s layers).
    """
    bands = shade(reweighted(gb, lights, samples, samplers))
    one, weights = brdf_layer(gb, lights, samplers, tracer, u)
    signal = shade(one).get(BRDF_GROUP)
    if signal is None:
        return bands
    for group, w in weights.items():
        bands[group] += signal * w[..., None]
    return bands
