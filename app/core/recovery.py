"""After a failed render: which of the last settings that rendered to go back to (Qt-free).

A render that fails must not leave the application failing on every later camera move
(the models would keep the value that broke it). The session keeps the settings of the
last request that rendered; when a newer one fails, the sections that differ go back to
the good ones, except the view: the camera the user moved stays where it is (a view alone
does not make a render fail, and going back to an old camera would jump).
"""

from __future__ import annotations

from dataclasses import fields

from app.core.settings import RenderSettings

#: sections a revert never touches (see the module docstring)
KEPT = ("view",)


def reverted_sections(failed: RenderSettings, good: RenderSettings | None) -> dict:
    """Section name -> the good section, for the sections (not :data:`KEPT`) that differ.

    Empty when nothing is known to have rendered (``good`` None) or only the view changed:
    then there is nothing to go back to and the failure is only reported.
    """
    if good is None:
        return {}
    return {name: getattr(good, name) for name in sorted(failed.changed_sections(good))
            if name not in KEPT}


def differing_sections(models: dict, good: RenderSettings | None) -> dict:
    """Like :func:`reverted_sections` when the models make no valid settings at all (a
    value the schema refuses, set by a script or a typed name): section name -> the good
    section, for the sections (not :data:`KEPT`) whose models hold other values."""
    if good is None:
        return {}
    return {name: getattr(good, name) for name, model in models.items() if name not in KEPT
            and any(getattr(model, f.name) != getattr(getattr(good, name), f.name)
                    for f in fields(getattr(good, name)))}


def changed_fields(failed, sections: dict) -> list[str]:
    """The fields a revert to ``sections`` changes, in the user's words ("material map").

    ``failed``: the settings that failed, or section name -> model (:func:`differing_sections`).
    """
    names = []
    for name, section in sections.items():
        now = failed[name] if isinstance(failed, dict) else getattr(failed, name)
        names += [f.name.replace("_", " ") for f in fields(section)
                  if getattr(section, f.name) != getattr(now, f.name)]
    return names


def restore(models: dict, sections: dict) -> None:
    """Set each model (section name -> evented model) to its section's values."""
    for name, section in sections.items():
        model = models[name]
        for f in fields(section):
            if getattr(model, f.name) != getattr(section, f.name):
                setattr(model, f.name, getattr(section, f.name))


def cause(exc: BaseException) -> str:
    """The error in one line, as the reader or stage said it (no class name, no traceback)."""
    return " ".join(str(exc).split()) or type(exc).__name__
