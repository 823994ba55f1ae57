"""Light-group band images in a spectral OpenEXR, with what an outside tool needs to relight.

:func:`spectral.io.images.write_spectral_exr` (``groups=``, a
:class:`~spectral.render.light_groups.SpectralGroups`) adds every group's N band images
to the spectral EXR as FLOAT channels, one layer per group, and writes in the header G,
the grid, each group's illuminant, SPD, factor and exposure constant k_g, so that
v = Σ_g f_g k_g S_g ⊙ (G c_g) reproduces the file's ``S0.<λ>nm`` channels and a new S_g or
f_g relights without rendering again. Layout in ``docs/formats.md``.

Channels: ``group.<escaped name>.band<i>`` (i = 0 … N − 1, at least two digits); the name is
UTF-8 with every byte outside ``[A-Za-z0-9_-]`` written ``%XX`` (upper-case hex), so
``env:R`` is the layer ``group.env%3AR`` and a name never adds a layer level (no '.').

Header: ``spectracadGroupsVersion`` (string, "1.0") and ``spectracadGroups``, a JSON
string. The OpenEXR binding stores floats and float arrays only as float32; G and the
SPDs are float64 and an exact relight needs them, so they are JSON numbers (Python writes
the shortest repr, which reads back to the same float64).
"""

from __future__ import annotations

import json
import math

import numpy as np

from spectral.core.errors import SpectralError
from spectral.render.light_groups import LightGroupBands, SpectralGroups, finite_array

GROUPS_VERSION = "1.0"
VERSION_ATTRIBUTE = "spectracadGroupsVersion"
DATA_ATTRIBUTE = "spectracadGroups"
LAYER_PREFIX = "group."
#: OpenEXR keeps channel names up to 255 bytes and cuts longer ones without a word
MAX_CHANNEL_NAME = 255
_SAFE = frozenset(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def group_layer(name: str) -> str:
    """The layer of a light group's bands: ``group.<name>``, escaped (``env:R`` -> ``group.env%3AR``)."""
    if not isinstance(name, str) or not name:
        raise SpectralError(f"a light group name must be a non-empty string, got {name!r}")
    escaped = "".join(chr(b) if b in _SAFE else f"%{b:02X}" for b in name.encode("utf-8"))
    return LAYER_PREFIX + escaped


def group_channel_name(name: str, band: int) -> str:
    """Channel of band ``band`` (0-based) of a light group, e.g. ``group.env%3AR.band03``."""
    return f"{group_layer(name)}.band{int(band):02d}"


def groups_layout(sg: SpectralGroups, shape: tuple, wavelengths: np.ndarray) -> tuple[dict, dict]:
    """(channels, header attributes) of ``sg`` for an EXR of ``shape`` (H, W) on ``wavelengths``."""
    if not isinstance(sg, SpectralGroups):
        raise SpectralError(f"groups must be SpectralGroups, got {type(sg).__name__}")
    if sg.shape != tuple(shape):
        raise SpectralError(f"groups: band images are {sg.shape}, the spectral image {tuple(shape)}")
    wl = np.asarray(wavelengths, float)
    if sg.wavelengths.shape != wl.shape or not np.allclose(sg.wavelengths, wl, rtol=0, atol=1e-6):
        raise SpectralError(f"groups: grid of {sg.wavelengths.size} wavelengths differs from "
                            f"the spectral image's {wl.size}")
    return groups_channels(sg), groups_header(sg)


def groups_channels(sg: SpectralGroups) -> dict[str, np.ndarray]:
    """Channel name -> (H, W) float32 plane for every band of every group."""
    for g in sg.groups:
        last = group_channel_name(g.name, g.bands.shape[2] - 1)
        if len(last.encode()) > MAX_CHANNEL_NAME:
            raise SpectralError(f"group {g.name[:40]!r}: its channel {last[:50]}… is longer than "
                                f"{MAX_CHANNEL_NAME} bytes (OpenEXR's limit)")
    return {group_channel_name(g.name, i): np.ascontiguousarray(g.bands[..., i])
            for g in sg.groups for i in range(g.bands.shape[2])}


def groups_header(sg: SpectralGroups) -> dict[str, str]:
    """The two header attributes: the version and the JSON relight data."""
    data = {
        "wavelengths_nm": sg.wavelengths.tolist(),
        "band_centers_nm": sg.band_centers_nm.tolist(),
        "G": sg.G.tolist(),
        "exposure": sg.exposure,
        "observer": sg.observer,
        "ybar": sg.ybar().tolist(),
        "groups": [{"name": g.name, "layer": group_layer(g.name), "illuminant": g.illuminant,
                    "spd": g.spd.tolist(), "factor": g.factor, "k": sg.exposure_constant(g)}
                   for g in sg.groups],
    }
    return {VERSION_ATTRIBUTE: GROUPS_VERSION, DATA_ATTRIBUTE: json.dumps(data, allow_nan=False)}


def groups_from_exr(path, header: dict, channels: dict, wavelengths: np.ndarray) -> SpectralGroups:
    """The :class:`SpectralGroups` of an EXR's header and channels, checked.

    ``wavelengths``: the (M,) nm of the file's ``S0`` channels. Raises :class:`SpectralError`
    naming the file, the attribute or channel and what was expected.
    """
    data = _relight_data(path, header)
    field = _Fields(path, data)
    wl = field.array("wavelengths_nm", (None,))
    if wl.shape != np.shape(wavelengths) or not np.allclose(wl, wavelengths, rtol=0, atol=1e-6):
        raise SpectralError(f"{path}: {DATA_ATTRIBUTE} field 'wavelengths_nm': expected the "
                            f"{np.size(wavelengths)} wavelengths of the S0 channels, got {wl.size} others")
    G = field.array("G", (wl.size, None))
    centers = field.array("band_centers_nm", (G.shape[1],))
    observer, exposure = field.get("observer", str), field.get("exposure", float)
    groups = [_group_from_exr(path, f"groups[{i}]", g, channels, wl.size, G.shape[1])
              for i, g in enumerate(field.get("groups", list))]
    try:
        sg = SpectralGroups(tuple(groups), G, wl, centers, exposure, observer)
    except SpectralError as exc:
        raise SpectralError(f"{path}: {DATA_ATTRIBUTE}: {exc}") from exc
    _check_constants(path, sg, field.array("ybar", (wl.size,)), data["groups"])
    return sg


def _relight_data(path, header: dict) -> dict:
    version = header.get(VERSION_ATTRIBUTE)
    if version is None:
        raise SpectralError(f"{path}: no '{VERSION_ATTRIBUTE}' attribute: the EXR holds no "
                            "light-group bands (write it with --spectral-groups)")
    if not isinstance(version, str) or version.split(".")[0] != GROUPS_VERSION.split(".")[0]:
        raise SpectralError(f"{path}: attribute '{VERSION_ATTRIBUTE}': expected '1.x', got {version!r}")
    text = header.get(DATA_ATTRIBUTE)
    if not isinstance(text, str):
        raise SpectralError(f"{path}: attribute '{DATA_ATTRIBUTE}': expected a JSON string, got "
                            f"{'nothing' if text is None else type(text).__name__}")
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise SpectralError(f"{path}: attribute '{DATA_ATTRIBUTE}': not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise SpectralError(f"{path}: attribute '{DATA_ATTRIBUTE}': expected a JSON object, "
                            f"got {type(data).__name__}")
    return data


class _Fields:
    """Typed access to one JSON object of the header, each error naming file and field."""

    def __init__(self, path, data: dict, prefix: str = ""):
        self.path, self.data, self.prefix = path, data, prefix

    def _where(self, key: str) -> str:
        return f"{self.path}: {DATA_ATTRIBUTE} field '{self.prefix}{key}'"

    def get(self, key: str, kind: type):
        if key not in self.data:
            raise SpectralError(f"{self._where(key)}: missing")
        value = self.data[key]
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)) if kind is float \
            else isinstance(value, kind)
        if not ok:
            raise SpectralError(f"{self._where(key)}: expected {kind.__name__}, got {value!r:.60}")
        return value

    def array(self, key: str, shape: tuple) -> np.ndarray:
        return finite_array(self.get(key, list), shape, self._where(key))


def _group_from_exr(path, where: str, obj, channels: dict, m: int, n: int) -> LightGroupBands:
    if not isinstance(obj, dict):
        raise SpectralError(f"{path}: {DATA_ATTRIBUTE} field '{where}': expected an object")
    field = _Fields(path, obj, where + ".")
    name = field.get("name", str)
    layer = field.get("layer", str)
    if not name or layer != group_layer(name):
        raise SpectralError(f"{field._where('layer')}: expected {group_layer(name or '?')!r} "
                            f"for the group {name!r}, got {layer!r}")
    planes = [_channel(path, name, group_channel_name(name, i), channels, n) for i in range(n)]
    extra = sorted(set(c for c in channels if c.startswith(layer + ".")) - set(
        group_channel_name(name, i) for i in range(n)))
    if extra:
        raise SpectralError(f"{path}: channel {extra[0]!r}: group {name!r} has N = {n} bands "
                            f"(band00 … band{n - 1:02d}) by the header's G")
    return LightGroupBands(name, np.stack(planes, axis=-1), field.get("illuminant", str),
                           field.array("spd", (m,)), field.get("factor", float))


def _channel(path, group: str, name: str, channels: dict, n: int) -> np.ndarray:
    if name not in channels:
        raise SpectralError(f"{path}: channel {name!r} missing: group {group!r} needs N = {n} "
                            f"FLOAT channels {group_channel_name(group, 0)!r} …")
    pix = np.asarray(channels[name])
    if pix.dtype != np.float32 or pix.ndim != 2:
        raise SpectralError(f"{path}: channel {name!r}: expected a FLOAT (float32) plane, "
                            f"got {pix.dtype} of shape {pix.shape}")
    return pix


def _check_constants(path, sg: SpectralGroups, ybar: np.ndarray, stored: list) -> None:
    """The stored ȳ and k_g are what this library computes from the observer and SPDs."""
    if not np.allclose(ybar, sg.ybar(), rtol=1e-9, atol=1e-12):
        worst = float(np.max(np.abs(ybar - sg.ybar())))
        raise SpectralError(f"{path}: {DATA_ATTRIBUTE} field 'ybar': expected the ȳ of "
                            f"{sg.observer} on the grid, got values up to {worst:.3g} off")
    for i, (g, obj) in enumerate(zip(sg.groups, stored, strict=True)):
        k = _Fields(path, obj, f"groups[{i}].").get("k", float)
        want = sg.exposure_constant(g)
        if not math.isclose(k, want, rel_tol=1e-9):
            raise SpectralError(f"{path}: {DATA_ATTRIBUTE} field 'groups[{i}].k': expected "
                                f"π·exposure·100/(Δλ Σ ȳ S) = {want:.9g} from its spd, got {k!r}")
