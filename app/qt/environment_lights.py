"""The session's environment lights: choosing a map, and the light groups each map's file holds.

A map is read in the render worker before it lights anything (:func:`app.core.render_jobs.
environment_groups`): only a readable lat-long map replaces the environment light, and its
light groups (one per component of its file: a spectral EXR's ``<group>:S0`` ..) are known
from then on. :class:`EnvironmentLights` belongs to one :class:`app.qt.qt_session.Session`
and changes its models on the GUI thread only.
"""

from __future__ import annotations

from app.core import environments as env
from app.core import light_edits, render_jobs


class EnvironmentLights:
    """The environment choices and known light groups of ``session`` (see the module docstring)."""

    def __init__(self, session):
        self.session = session
        self._choice = 0  # the newest environment choice (a slow read never undoes a later one)
        self._groups: dict[tuple, tuple] = {}  # (file, group prefix) -> its light groups, as read
        self._reading: set[tuple] = set()

    def choose(self, path) -> None:
        """Light the part with the lat-long map ``path`` too (None: remove the environment).

        The map is read in the worker first (the pipeline keeps it for the render); only a
        readable lat-long map replaces the environment light (the other lights stay, and
        its rotation and intensity: the groups' factor moves to the new map's groups), else
        the notifier says why and the lights are left as they were. The environment is
        removed only while another light remains (:func:`app.core.light_edits.can_remove`).
        """
        session = self.session
        lights, self._choice = session.state.lights, self._choice + 1
        current, choice = env.environment_of(lights.sources), self._choice
        if path is None:
            if current is not None:
                try:
                    lights.sources = light_edits.removed(lights.sources, lights.sources.index(current))
                except ValueError as exc:
                    session.notifier.error("Environment", exc)
            return
        try:
            spec = env.environment_spec(path, (current.rotation_deg or 0.0) if current else 0.0)
        except ValueError as exc:
            session.notifier.error("Environment", exc)
            return

        def chosen(groups) -> None:
            if choice != self._choice:  # a later choice wins
                return
            now = env.environment_of(lights.sources)
            old = self.groups(now) if now is not None else ()
            self.learn(spec, groups)
            with session.one_render():  # one render for the lights and the groups' factors
                lights.sources = env.with_environment(lights.sources, spec)
                lights.group_scale = env.moved_groups(lights.group_scale, old, groups)

        session.worker.call_async(render_jobs.environment_groups, chosen,
                                  lambda exc: session.notifier.error("Environment", exc), args=(spec,))

    def groups(self, spec) -> tuple:
        """The light groups of environment ``spec``: one per component of its file as the worker
        read it (a spectral EXR: ``<group>:S0`` ..), else ``spec.groups`` (an RGB map's) until then."""
        return self._groups.get((spec.file, spec.group), spec.groups)

    def learn(self, spec, groups) -> None:
        """Keep the groups the worker read for ``spec``; the session says so when they are new."""
        key, groups = (spec.file, spec.group), tuple(groups)
        self._reading.discard(key)
        if self._groups.get(key) != groups:
            self._groups[key] = groups
            self.session.environment_groups_known.emit()

    def read_unknown(self, *_) -> None:
        """Ask the worker for the groups of environments set elsewhere (a saved view, a script);
        a bad file is left to the render to report."""
        for spec in self.session.state.lights.sources:
            key = (spec.file, spec.group)
            if spec.kind == "environment" and key not in self._groups and key not in self._reading:
                self._reading.add(key)
                self.session.worker.call_async(render_jobs.environment_groups,
                                               lambda groups, spec=spec: self.learn(spec, groups),
                                               lambda _exc, key=key: self._reading.discard(key), args=(spec,))
