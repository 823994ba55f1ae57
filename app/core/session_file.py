"""Session files (``.scsession``): a whole review saved as one versioned JSON document.

A session holds the full render settings (:class:`app.core.settings.RenderSettings`, its
own versioned section: parts' materials and material map, hidden parts, lights and light
groups, spectral, display, quality, camera and image size), the auto-quality mode and
target (:class:`app.core.state.QualityModel`) and named camera bookmarks. The CAD file and
material files it names are stored relative to the session file's folder where a relative
path exists, absolute otherwise, and resolved against that folder on reading.

Reading validates at the boundary: a malformed document raises :class:`SessionError` (the
settings' error type) with one line per problem naming the file, the field and what was
expected. A referenced file that is missing is not an error: :func:`load_session` returns
one line per missing file next to a document that opens without it (a missing material
falls back to the default material, a missing part leaves the part to the caller).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, fields
from pathlib import Path

from app.core import settings_fields as P
from app.core.settings import SECTIONS, RenderSettings, SettingsError

FORMAT = "spectracad-session"
VERSION = 1
SUFFIX = ".scsession"
#: auto-quality modes (:class:`app.core.state.QualityModel.mode`)
QUALITY_MODES = ("manual", "auto")
SessionError = SettingsError
_TOP_KEYS = {"format", "version", "settings", "quality", "bookmarks"}
DEFAULT_MATERIAL = next(f.default for f in fields(SECTIONS["scene"]) if f.name == "material")


@dataclass(frozen=True)
class Bookmark:
    """A named camera (``camera`` a :class:`~app.core.settings.CameraSpec`)."""

    name: str
    camera: P.CameraSpec


@dataclass(frozen=True)
class SessionDoc:
    """What a session file holds, with paths resolved (absolute or as the user gave them)."""

    settings: RenderSettings
    quality_mode: str = "manual"
    target_de: float = 1.0
    bookmarks: tuple[Bookmark, ...] = ()


# ---------------------------------------------------------------------- paths
def is_material_file(name: str) -> bool:
    """A material value that names a file (not a bundled or registered material name)."""
    return name.endswith(".h5") or os.sep in name or "/" in name


def _stored(path: str, folder: Path) -> str:
    """``path`` relative to ``folder`` where that exists (same drive), else absolute."""
    absolute = Path(path).expanduser().absolute()
    try:
        return Path(os.path.relpath(absolute, folder.absolute())).as_posix()
    except ValueError:  # another drive: no relative path
        return str(absolute)


def _resolved(path: str, folder: Path) -> str:
    p = Path(path).expanduser()
    return os.path.abspath(p if p.is_absolute() else folder / p)  # normalised: no "a/../b"


def _map_paths(scene: dict, convert) -> dict:
    """The scene section's dict with its part and material files passed through ``convert``."""
    out = dict(scene)
    if out.get("part"):
        out["part"] = convert(out["part"])
    if isinstance(out.get("material"), str) and is_material_file(out["material"]):
        out["material"] = convert(out["material"])
    if isinstance(out.get("material_map"), dict):
        out["material_map"] = {k: convert(v) if isinstance(v, str) and is_material_file(v) else v
                               for k, v in out["material_map"].items()}
    return out


# ---------------------------------------------------------------------- writing
def session_to_dict(doc: SessionDoc, path: str | Path) -> dict:
    """The document of ``doc`` saved at ``path`` (paths made relative to its folder)."""
    folder = Path(path).parent
    settings = doc.settings.to_dict()
    settings["scene"] = _map_paths(settings["scene"], lambda p: _stored(p, folder))
    return {"format": FORMAT, "version": VERSION, "settings": settings,
            "quality": {"mode": doc.quality_mode, "target_de": doc.target_de},
            "bookmarks": [{"name": b.name, "camera": P.to_json(b.camera)} for b in doc.bookmarks]}


def save_session(doc: SessionDoc, path: str | Path) -> Path:
    """Write ``doc`` to ``path`` through a temporary file and a rename (never half a file)."""
    path = Path(path)
    text = json.dumps(session_to_dict(doc, path), indent=2) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------- reading
def load_session(path: str | Path) -> tuple[SessionDoc, list[str]]:
    """The session at ``path`` and one line per referenced file that is missing.

    Raises
    ------
    SessionError
        The file is unreadable or not a valid session; one line per problem.
    """
    text, source = P.read_document(str(path))
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise SessionError(f"{source}: cannot read JSON: {exc}") from exc
    return session_from_dict(data, source, Path(path).parent)


def session_from_dict(data, source: str, folder: Path) -> tuple[SessionDoc, list[str]]:
    """A validated :class:`SessionDoc` from a parsed document; paths resolved against ``folder``."""
    _check_header(data, source)
    problems = [f"{source}: {key}: unknown field" for key in sorted(set(data) - _TOP_KEYS)]
    settings_data = data.get("settings", RenderSettings().to_dict())
    if not isinstance(settings_data, dict):
        problems.append(f"{source}: settings: expected an object, got {type(settings_data).__name__}")
        settings_data = RenderSettings().to_dict()
    quality = _quality(data.get("quality", {}), source, problems)
    bookmarks = _bookmarks(data.get("bookmarks", []), source, problems)
    if isinstance(settings_data.get("scene"), dict):
        settings_data = {**settings_data, "scene": _map_paths(settings_data["scene"],
                                                              lambda p: _resolved(p, folder))}
    try:
        settings = RenderSettings.from_dict(settings_data, f"{source}: settings")
    except SettingsError as exc:
        problems += str(exc).splitlines()
    if problems:
        raise SessionError("\n".join(problems))
    settings, missing = _without_missing_files(settings, source)
    return SessionDoc(settings, *quality, bookmarks), missing


def _check_header(data, source: str) -> None:
    if not isinstance(data, dict):
        raise SessionError(f"{source}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise SessionError(f"{source}: format: expected {FORMAT!r}, got {data.get('format')!r}")
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= VERSION:
        raise SessionError(f"{source}: version: expected an integer 1..{VERSION}, got {version!r}")


def _quality(body, source: str, problems: list) -> tuple[str, float]:
    if not isinstance(body, dict):
        problems.append(f"{source}: quality: expected an object, got {type(body).__name__}")
        return "manual", 1.0
    problems += [f"{source}: quality.{k}: unknown field" for k in sorted(set(body) - {"mode", "target_de"})]
    mode = body.get("mode", "manual")
    if mode not in QUALITY_MODES:
        problems.append(f"{source}: quality.mode: expected one of {', '.join(QUALITY_MODES)}, got {mode!r}")
    try:
        target = P.positive(body.get("target_de", 1.0))
    except ValueError as exc:
        problems.append(f"{source}: quality.target_de: {exc}")
        target = 1.0
    return mode, target


def _bookmarks(body, source: str, problems: list) -> tuple[Bookmark, ...]:
    if not isinstance(body, list):
        problems.append(f"{source}: bookmarks: expected a list, got {type(body).__name__}")
        return ()
    out = []
    for i, item in enumerate(body):
        where = f"{source}: bookmarks[{i}]"
        if not isinstance(item, dict) or set(item) != {"name", "camera"}:
            problems.append(f"{where}: expected an object with name and camera, got {item!r:.80}")
            continue
        try:
            out.append(Bookmark(P.name(item["name"]), P.camera(item["camera"])))
        except (TypeError, ValueError) as exc:
            problems.append(f"{where}: {exc}")
    return tuple(out)


def _without_missing_files(settings: RenderSettings, source: str) -> tuple[RenderSettings, list[str]]:
    """``settings`` with missing material files replaced by the default; one line per missing file."""
    scene, missing = settings.scene, []
    if scene.part and not Path(scene.part).is_file():
        missing.append(f"{source}: settings.scene.part: CAD file {scene.part} not found")
    material = scene.material
    if is_material_file(material) and not Path(material).is_file():
        missing.append(f"{source}: settings.scene.material: material file {material} not found "
                       f"(using {DEFAULT_MATERIAL})")
        material = DEFAULT_MATERIAL
    kept = {}
    for part, name in scene.material_map.items():
        if is_material_file(name) and not Path(name).is_file():
            missing.append(f"{source}: settings.scene.material_map.{part}: material file {name} "
                           f"not found (the part takes {material})")
        else:
            kept[part] = name
    return settings.with_(material=material, material_map=kept), missing
