"""The jobs the GUI asks the render worker for, as module-level functions of the pipeline.

Every job is ``fn(pipeline, *args)`` with plain (picklable) arguments and result, so the same
call runs in the render thread or, pickled by reference, in the render process
(:mod:`app.core.render_process`), where no closure of the GUI can travel. Qt-free.
"""

from __future__ import annotations

import warnings

import cad


def load_scene(_pipe, path: str, allow_scripts: bool, allow_partial: bool = False):
    """The scene of ``path``, a coarse preview mesh and the load warnings in the user's words
    (one line each: :func:`cad.notes.in_user_words` of ``scene.warnings``). ``allow_partial``:
    read a file that looks truncated or damaged (``cad.load``).

    Returns
    -------
    (cad.Scene, cad.Mesh, list of str)
    """
    from cad.notes import in_user_words

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cad.CADWarning)  # they are scene.warnings, said below
        scene = cad.load(path, allow_scripts=allow_scripts, allow_partial=allow_partial)
    mesh = cad.tessellate(scene, deflection=max(scene.size * 2e-3, 1e-3))
    notes = [in_user_words(note) for note in scene.warnings]
    return scene, mesh, notes


def scene_outline(scene: cad.Scene) -> cad.Scene:
    """``scene`` without its kernel shapes: part names, colours and materials, path, warnings
    and the bounds (computed here, kept), for a process that shows but does not render it."""
    parts = [cad.Part(p.name, None, p.color, p.material) for p in scene.parts]
    outline = cad.Scene(parts, scene.path, list(scene.warnings))
    outline.__dict__["bounds"] = scene.bounds  # the cached_property's slot: no shapes to measure
    return outline


def probe(pipe, x: int, y: int):
    """:meth:`app.core.pipeline.Pipeline.probe` of pixel (x, y) of the last render."""
    return pipe.probe(int(x), int(y))


def spectral_info(pipe, settings):
    """:func:`app.core.spectral_info.spectral_info` with the pipeline's memo (None before a render)."""
    from app.core.spectral_info import spectral_info as info

    return info(settings, getattr(pipe, "memo", None))


def environment_groups(pipe, spec) -> tuple:
    """The light groups of environment ``spec``'s file (read and kept by the pipeline)."""
    from app.core import environments

    return tuple(environments.load_job(pipe, spec).groups)


def counters(pipe) -> dict:
    """How often each stage ran in the pipeline (tests: what a change re-ran); {} before a render."""
    return {} if pipe is None else dict(pipe.counters)


def gbuffer(pipe):
    """The G-buffer of the pipeline's current view."""
    return pipe.gbuffer()


def settings(pipe):
    """The settings of the pipeline's last render (None before one)."""
    return None if pipe is None else pipe.settings


def frame_bands(_pipe, frame) -> dict:
    """The band images of ``frame`` (in the render process: of its copy of the shown frame)."""
    return dict(frame.bands)


def loaded_modules(_pipe, prefixes: tuple[str, ...]) -> list[str]:
    """The imported top-level modules among ``prefixes`` (tests: no Qt, no VTK in the renderer)."""
    import sys

    return sorted({name.split(".")[0] for name in sys.modules} & set(prefixes))


def fail(_pipe, message: str):
    """Raise a ValueError with ``message`` (tests: a job's error reaches its caller)."""
    raise ValueError(message)


def report_until_cancelled(_pipe, progress, poll_s: float = 0.01):
    """Report 0 to ``progress``, then wait for its cancel and raise ExportCancelled (tests: a
    cancel reaches a job while it runs)."""
    import time

    progress.report(0.0)
    while not progress.cancelled:
        time.sleep(poll_s)
    progress.check()


def choose_quality(pipe, settings, target_de: float):
    """:func:`app.core.quality.choose` for ``settings`` (the view without quality changes).

    The worker's pipeline gives the loaded scene; the choice starts from ``settings`` so that
    an earlier choice never feeds into the next one.
    """
    from app.core import quality
    from app.core.pipeline import Pipeline

    if pipe is None or str(pipe.settings.part) != str(settings.part):
        raise RuntimeError("auto quality: the view has no rendered part yet; open a part first")
    return quality.choose(Pipeline(pipe.scene, settings), target_de)


def compare(pipe, base, sides, white: str = "A"):
    """:func:`app.core.compare.compare_job`, its sides' frames without band images (the
    comparison shows and exports their sRGB and coverage only; the bands, tens of MB, would
    travel back from a render process for nothing)."""
    import dataclasses

    from app.core import compare as cmp_mod

    cmp = cmp_mod.compare_job(pipe, base, sides, white)
    return dataclasses.replace(cmp, frame_a=dataclasses.replace(cmp.frame_a, bands={}),
                               frame_b=dataclasses.replace(cmp.frame_b, bands={}))


def export_comparison(_pipe, cmp, path, probes=()):
    """:func:`app.core.compare_export.export_comparison` (after the renders queued before it)."""
    from app.core import compare_export

    return compare_export.export_comparison(cmp, path, probes)
