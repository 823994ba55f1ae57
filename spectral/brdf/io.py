"""HDF5 storage and validation of :class:`spectral.MeasuredBRDF` (schema: docs/formats.md).

Only plain numeric datasets and scalar/string attributes are written or read: no
pickled objects, no object or opaque dtypes (h5py never unpickles anything).
"""

from __future__ import annotations

import io
import json
import os
import shutil
from pathlib import Path

import numpy as np

from spectral.brdf import h5_checks as h5
from spectral.brdf import sample_prior_io
from spectral.brdf.grid import AXES, AngleGrid
from spectral.core.errors import SpectralError, SpectralWriteError

FORMAT_NAME = "spectracad-measured-brdf"
SUPPORTED_MAJOR = "1"
#: negative signals below −NEGATIVE_TOLERANCE × max(signal) are invalid (dark-noise floor)
NEGATIVE_TOLERANCE = 0.02
#: every band must respond somewhere in this range (nm)
VISIBLE_NM = (380.0, 780.0)
#: free space kept beyond the file's size when writing (bytes: the directory entry, the
#: file system's own bookkeeping)
FREE_SPACE_MARGIN = 64 << 10
#: the first format version of each grid kind (older readers reject newer kinds by name)
KIND_VERSION = {"full4d": (1, 0), "isotropic3d": (1, 0), "halfdiff3d": (1, 1)}
_REQUIRED_ROOT_ATTRS = ("format", "format_version", "calibration_scale", "isotropic",
                        "reciprocal")


def write_brdf(path, brdf, *, extra=None) -> None:
    """Write ``brdf`` to ``path`` atomically and safely on a full disk.

    The HDF5 file is built in memory first: HDF5 itself never writes to the disk, because
    a full disk in the middle of an HDF5 write can crash the process when the file is
    closed (h5py 3.16 / HDF5 2.0 with a gzip dataset: SIGSEGV, measured in
    ``docs/rig.md``). The image's exact size is checked against the free space, written
    to a temporary file beside ``path`` with plain writes (a full disk is then an
    ordinary ``ENOSPC``), fsynced, read back and checked, then renamed over ``path``:
    never a half-written file under the final name, and an existing file is replaced only
    by a complete one.

    Parameters
    ----------
    path : str or Path
    brdf : MeasuredBRDF
    extra : callable(h5py.File), optional
        Writes further groups into the same file before it is committed (the spectral
        samples of a spectroradiometer run), so the whole file is atomic.

    Raises
    ------
    SpectralWriteError
        One line naming the file and the cause (the free space when the disk is full).
    """
    path = Path(path)
    image = _file_image(brdf, extra)
    _check_free_space(path, len(image))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        _write_bytes(tmp, image)
        read_brdf(tmp)  # what was written reads back
        os.replace(tmp, path)
    except OSError as exc:
        reason = os.strerror(exc.errno) if exc.errno else str(exc).splitlines()[0]
        raise SpectralWriteError(f"{path}: cannot write the material file ({reason}; "
                            f"{_free_mib(path)} free)") from exc
    finally:
        tmp.unlink(missing_ok=True)


def _file_image(brdf, extra) -> bytes:
    """The bytes of the HDF5 file of ``brdf`` (+ ``extra`` groups), built in memory."""
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        _write_open(f, brdf)
        if extra is not None:
            extra(f)
    return buffer.getvalue()


def _write_bytes(path: Path, image: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view = memoryview(image)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)


def _free_mib(path: Path) -> str:
    folder = path.parent if str(path.parent) else Path(".")
    try:
        return f"{shutil.disk_usage(folder).free / 2**20:.2f} MiB"
    except OSError:
        return "unknown"


def _check_free_space(path: Path, nbytes: int) -> None:
    folder = path.parent if str(path.parent) else Path(".")
    try:
        free = shutil.disk_usage(folder).free
    except OSError as exc:
        raise SpectralWriteError(f"{path}: cannot write there ({exc.strerror or exc})") \
            from exc
    need = int(nbytes) + FREE_SPACE_MARGIN
    if free < need:
        raise SpectralWriteError(f"{path}: not enough free disk space ({free / 2**20:.2f} "
                                 f"MiB free, {need / 2**20:.2f} MiB needed): free some space "
                                 "or choose another folder")


def _write_open(f, brdf) -> None:
    """The datasets and attributes of ``brdf`` into the open h5py file ``f``."""
    f.attrs["format"] = FORMAT_NAME
    f.attrs["format_version"] = written_version(brdf.format_version, brdf.grid.kind)
    f.attrs["name"] = str(brdf.name)
    f.attrs["calibration_scale"] = float(brdf.calibration_scale)
    f.attrs["isotropic"] = bool(brdf.isotropic)
    f.attrs["reciprocal"] = bool(brdf.reciprocal)
    f.attrs["provenance"] = json.dumps(brdf.provenance, sort_keys=True, default=str)
    ds = f.create_dataset("signals", data=np.asarray(brdf.signals), compression="gzip",
                          shuffle=True)
    ds.attrs["axes"] = ",".join(brdf.grid.names + ("band",))
    g = f.create_group("grid")
    g.attrs["kind"] = brdf.grid.kind
    g.attrs["units"] = "rad"
    if brdf.grid.rule:
        g.attrs["rule"] = str(brdf.grid.rule)
    for name in brdf.grid.names:
        g.create_dataset(name, data=brdf.grid[name])
    b = f.create_group("bands")
    b.create_dataset("wavelengths", data=np.asarray(brdf.band_wavelengths, float))
    b.create_dataset("H", data=np.asarray(brdf.H, float))
    b.create_dataset("centers_nm", data=np.asarray(brdf.band_centers_nm, float))
    if getattr(brdf, "sample_prior", None) is not None:
        sample_prior_io.write_group(f, brdf.sample_prior)


def _version_tuple(version: str) -> tuple[int, int]:
    major, _, minor = str(version).partition(".")
    try:
        return int(major), int(minor.split(".")[0] or 0)
    except ValueError:
        return 0, 0


def written_version(version: str, kind: str) -> str:
    """The format version a file needs: ``version``, raised to the first one of ``kind``."""
    need = KIND_VERSION[kind]
    return str(version) if _version_tuple(version) >= need else f"{need[0]}.{need[1]}"


def read_brdf(path) -> dict:
    """Fields of a MeasuredBRDF read from ``path``; SpectralError names file, field and reason.

    Special files (FIFOs, devices, directories) are refused before opening; every object is
    read through :mod:`spectral.brdf.h5_checks` (no external storage, declared sizes
    limited, strict attribute types).
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such material file")
    if not path.is_file():
        raise SpectralError(f"{path}: not a regular file (a directory, FIFO or device is "
                            "refused)")
    try:
        with h5py.File(path, "r") as f:
            return _read_open(f, path)
    except SpectralError:
        raise
    except KeyError as exc:
        raise SpectralError(f"{path}: missing field {exc}") from exc
    except (OSError, RuntimeError, ValueError, TypeError) as exc:  # h5py on a damaged file
        raise SpectralError(f"{path}: not a readable HDF5 material file ({exc})") from exc


def _read_open(f, path: Path) -> dict:
    missing = [a for a in _REQUIRED_ROOT_ATTRS if a not in f.attrs]
    if missing:
        raise SpectralError(f"{path}: missing attributes {missing}")
    fmt = h5.attr_text(f.attrs, "format", path)
    if fmt != FORMAT_NAME:
        raise SpectralError(f"{path}: format is {fmt!r}, expected {FORMAT_NAME!r}")
    version = h5.attr_text(f.attrs, "format_version", path)
    if version.split(".")[0] != SUPPORTED_MAJOR:
        raise SpectralError(f"{path}: format version {version} not supported "
                            f"(this reader: {SUPPORTED_MAJOR}.x)")
    grid_group, bands = _group(f, "grid", path), _group(f, "bands", path)
    kind = h5.attr_text(grid_group.attrs, "kind", path)
    if kind not in AXES:
        raise SpectralError(f"{path}: unknown grid kind {kind!r}")
    if _version_tuple(version) < KIND_VERSION[kind]:
        need = ".".join(map(str, KIND_VERSION[kind]))
        raise SpectralError(f"{path}: grid kind {kind!r} needs format version >= {need}, "
                            f"file says {version}")
    rule = h5.attr_text(grid_group.attrs, "rule", path, default="")  # absent before 1.1
    try:
        grid = AngleGrid(kind, {n: h5.dataset(grid_group, n, path) for n in AXES[kind]}, rule)
    except SpectralError as exc:
        if str(path) in str(exc):
            raise
        raise SpectralError(f"{path}: {exc}") from exc
    return {
        "signals": h5.dataset(f, "signals", path, floats_only=True),
        "grid": grid,
        "band_wavelengths": h5.dataset(bands, "wavelengths", path),
        "H": h5.dataset(bands, "H", path),
        "band_centers_nm": h5.dataset(bands, "centers_nm", path),
        "calibration_scale": h5.attr_number(f.attrs, "calibration_scale", path),
        "isotropic": h5.attr_bool(f.attrs, "isotropic", path),
        "reciprocal": h5.attr_bool(f.attrs, "reciprocal", path),
        "provenance": h5.attr_json_object(f.attrs, "provenance", path),
        "name": h5.attr_text(f.attrs, "name", path, default=path.stem) or path.stem,
        "format_version": version,
        "sample_prior": sample_prior_io.read_group(f, path),
    }


def _group(f, name: str, path: Path):
    import h5py

    if name not in f or not isinstance(f.get(name, getlink=True), h5py.HardLink):
        raise SpectralError(f"{path}: missing group /{name}")
    g = f[name]
    if not isinstance(g, h5py.Group):
        raise SpectralError(f"{path}: /{name} is a {type(g).__name__}, expected a group")
    return g


def validate_fields(brdf, source: str) -> None:
    """All checks of :meth:`MeasuredBRDF.validate`; the first failure raises."""
    if not isinstance(brdf.grid, AngleGrid):
        raise SpectralError(f"{source}: grid must be an AngleGrid, got {type(brdf.grid).__name__}")
    s = np.asarray(brdf.signals)
    if s.dtype.name not in ("float32", "float64"):
        raise SpectralError(f"{source}: signals must be float32/float64, got {s.dtype}")
    if s.shape[:-1] != brdf.grid.shape or s.ndim != len(brdf.grid.shape) + 1:
        raise SpectralError(f"{source}: signals shape {s.shape}, expected grid shape "
                            f"{brdf.grid.shape} + (N,)")
    _check_bands(brdf, s.shape[-1], source)
    if not np.all(np.isfinite(s)):
        raise SpectralError(f"{source}: signals contain {np.count_nonzero(~np.isfinite(s))} "
                            "NaN/inf values")
    _check_negative(s, source)
    if not (np.isfinite(brdf.calibration_scale) and brdf.calibration_scale > 0):
        raise SpectralError(f"{source}: calibration_scale must be > 0, "
                            f"got {brdf.calibration_scale}")
    if brdf.grid.kind != "full4d" and not brdf.isotropic:
        raise SpectralError(f"{source}: an {brdf.grid.kind} grid needs isotropic=True")
    if not isinstance(brdf.provenance, dict):
        raise SpectralError(f"{source}: provenance must be a dict")


def _check_bands(brdf, n: int, source: str) -> None:
    wl = np.asarray(brdf.band_wavelengths, float)
    H = np.asarray(brdf.H, float)
    centers = np.asarray(brdf.band_centers_nm, float)
    if wl.ndim != 1 or wl.size < 2 or np.any(np.diff(wl) <= 0):
        raise SpectralError(f"{source}: band_wavelengths must be 1-D strictly increasing")
    if H.shape != (n, wl.size):
        raise SpectralError(f"{source}: H shape {H.shape}, expected ({n}, {wl.size})")
    if centers.shape != (n,):
        raise SpectralError(f"{source}: band_centers_nm shape {centers.shape}, expected ({n},)")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(centers)) and np.all(np.isfinite(wl))):
        raise SpectralError(f"{source}: H, band wavelengths and band centres must be finite")
    _check_sensitivity(H, wl, source)


def _check_sensitivity(H: np.ndarray, wl: np.ndarray, source: str) -> None:
    """Every band must see the visible range: a band with no visible response renders black."""
    peak = float(np.max(np.abs(H))) if H.size else 0.0
    if H.size and H.min() < -NEGATIVE_TOLERANCE * peak:
        raise SpectralError(f"{source}: H goes down to {H.min():g}, expected sensitivities >= 0")
    visible = (wl >= VISIBLE_NM[0]) & (wl <= VISIBLE_NM[1])
    blind = [k for k in range(H.shape[0]) if not np.any(H[k, visible] > 0)]
    if blind:
        raise SpectralError(f"{source}: band(s) {blind} have no sensitivity in the visible range "
                            f"{VISIBLE_NM[0]:g}-{VISIBLE_NM[1]:g} nm (H zero, negative or "
                            "outside it)")


def _check_negative(s: np.ndarray, source: str) -> None:
    peak = float(np.max(np.abs(s))) if s.size else 0.0
    floor = -NEGATIVE_TOLERANCE * peak
    if s.size and s.min() < floor:
        raise SpectralError(f"{source}: signals go down to {s.min():g}, below the noise floor "
                            f"{floor:g} ({NEGATIVE_TOLERANCE:g} × peak {peak:g})")
