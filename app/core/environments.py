"""An environment light in the application: the bundled maps, and the environment of a light list.

Qt-free helpers of the GUI's environment picker (:class:`app.qt.qt_environment.QtEnvironment`)
and the session (:meth:`app.qt.qt_session.Session.choose_environment`):

* :func:`bundled_environments`: name -> path of the maps in ``resources/environments``;
* :func:`environment_spec`, :func:`environment_of`, :func:`with_environment`: an environment
  spec (checked by the settings schema), the environment of a light tuple, and the tuple with
  it added, replaced or removed (every other light kept, in its place);
* :func:`environment_intensity`, :func:`scaled_groups`, :func:`moved_groups`: the
  environment's brightness as the factor of its light groups (``lights.group_scale``).
  The spec's own ``intensity`` (the ``scale`` of :class:`cad.EnvironmentLight`) is part of
  the ray-cast key, so changing it would ray cast again; the light groups' factor is a
  relight (the environment's light and BRDF samples, and their MIS weights, do not depend
  on its scale: the relight is exact). The groups are one per component of the file: an
  RGB map's ``<group>:R|G|B`` (``LightSpec.groups``) or a spectral EXR's ``<group>:S0`` ..,
  known once the file is read (the session asks the worker).

The environment the GUI edits is the first of kind ``"environment"`` in the lights.
"""

from __future__ import annotations

from pathlib import Path

from app.core.settings import LightSpec
from app.core.settings_fields import ENVIRONMENT_GROUP, light


def bundled_environments() -> dict[str, Path]:
    """Name (file stem) -> path of every lat-long map bundled in ``resources/environments``."""
    import resources
    from spectral.io.environment_maps import SUFFIXES

    folder = resources.path("environments")
    return {p.stem: p for p in sorted(folder.iterdir()) if p.suffix.lower() in SUFFIXES}


def environment_spec(file, rotation_deg: float = 0.0, group: str = ENVIRONMENT_GROUP) -> LightSpec:
    """The environment light of map ``file`` (checked: an .exr/.hdr name; not yet read).

    Raises ``ValueError`` (the settings parser's message) for a file the schema refuses.
    """
    return light({"kind": "environment", "file": str(file), "rotation_deg": float(rotation_deg),
                  "group": group})


def environment_of(sources) -> LightSpec | None:
    """The first environment light of ``sources``, or None."""
    return next((spec for spec in sources if spec.kind == "environment"), None)


def with_environment(sources, spec: LightSpec | None) -> tuple:
    """``sources`` with its (first) environment replaced by ``spec``: appended when it had
    none, removed when ``spec`` is None; every other light is kept where it was."""
    out, done = [], False
    for current in sources:
        if current.kind == "environment" and not done:
            done = True
            if spec is not None:
                out.append(spec)
        else:
            out.append(current)
    if spec is not None and not done:
        out.append(spec)
    return tuple(out)


def environment_intensity(spec: LightSpec, group_scale: dict, groups=None) -> float:
    """The factor on the environment's radiance: its spec's intensity × its light groups'
    factor (that of its first group; :func:`scaled_groups` keeps them equal).

    ``groups``: the environment's light groups, one per component of its file (a spectral
    EXR's ``<group>:S0`` .. are known once it is read, see ``Pipeline.light_groups``);
    default ``spec.groups``, an RGB map's ``<group>:R|G|B``.
    """
    groups = spec.groups if groups is None else groups
    return spec.intensity * float(group_scale.get(groups[0], 1.0))


def scaled_groups(spec: LightSpec, group_scale: dict, intensity: float, groups=None) -> dict:
    """``group_scale`` with the environment's ``groups`` (default ``spec.groups``) set so that
    its intensity is ``intensity``.

    The spec's intensity must be > 0: a 0 stays dark whatever the factor.
    """
    if not spec.intensity > 0:
        raise ValueError(f"the environment's own intensity is {spec.intensity:g}: no factor brightens it")
    factor = float(intensity) / spec.intensity
    return {**group_scale, **{group: factor for group in (spec.groups if groups is None else groups)}}


def moved_groups(group_scale: dict, old_groups, new_groups) -> dict:
    """``group_scale`` after an environment's groups changed from ``old_groups`` to
    ``new_groups`` (another map: an RGB map's three, a spectral EXR's K): the old entries
    dropped, the new groups given the old first group's factor (the intensity carries over)."""
    old_groups, new_groups = tuple(old_groups), tuple(new_groups)
    if old_groups == new_groups:
        return dict(group_scale)
    out = {g: v for g, v in group_scale.items() if g not in old_groups}
    if old_groups and old_groups[0] in group_scale:
        out.update({g: group_scale[old_groups[0]] for g in new_groups})
    return out


def load_job(pipe, spec: LightSpec):
    """Worker job: read and check the map of ``spec`` (the pipeline memoises it for the
    render that follows); raises ``spectral.SpectralError`` for a bad file."""
    from app.core import stages

    return stages.environment_light(spec) if pipe is None else pipe.environment_light(spec)
