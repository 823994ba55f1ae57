"""Lights dock: add and remove lights, and one box per light to edit it.

Binds to :class:`app.core.state.LightModel`. Every user action sets ``sources`` once
(the whole new tuple, checked by the settings schema), so one render follows: "Add
light" adds a light placed around the part (:func:`app.core.light_edits.new_light`,
from the scene's bounds the dock is given), "Remove" drops one (never the only one: a
render needs a light; an environment counts), and each
:class:`~app.qt.qt_light_editor.QtLightEditor` reports its edits. The boxes are rebuilt
when lights come, go or change kind, and otherwise updated from the model inside signal
blockers, so a model change never commits back.

An environment has no box here: the Environment box above the lights owns it (map,
rotation, intensity; :mod:`app.qt.qt_environment`). Lights keep their place in
``sources`` as their number ("Light 2" is ``sources[1]``; ``editor(i)``, ``controls(i)``,
``remove_light(i)`` take that index); new lights go before the environments
(:func:`app.core.light_edits.added`), so the boxes are numbered 1..n.

Angles are a directional light's: azimuth in the xy plane from +x, elevation above it;
the light travels *from* that direction towards the part (:func:`light_angles`).
"""

from __future__ import annotations

from PySide6.QtWidgets import QLabel, QMenu, QToolButton, QVBoxLayout, QWidget

from app.core import light_edits as E
from app.core.light_edits import light_angles, light_vector  # noqa: F401 (public names, as before)
from app.qt.qt_light_editor import QtLightEditor
from app.qt.signals import signals_blocked

#: the "Add light" menu: (kind, label)
ADD_ACTIONS = (("directional", "Directional light"), ("point", "Point light"),
               ("rect", "Rect area light"), ("sphere", "Sphere area light"))


class QtLights(QWidget):
    """"Add light", a message line and one editor box per light of the model but environments.

    ``bounds``: a callable giving the open part's bounds ``(lo, hi)`` in mm, or None.
    """

    def __init__(self, model, parent=None, *, bounds=lambda: None):
        super().__init__(parent)
        self.model, self.bounds = model, bounds
        self.add_button = QToolButton(text="Add light ▾", popupMode=QToolButton.InstantPopup)
        # the style draws its arrow over the text in a narrow dock: the text carries it instead
        self.add_button.setStyleSheet("QToolButton::menu-indicator { image: none; }")
        self.add_button.setToolTip("Add a light, placed around the part")
        menu = QMenu(self.add_button)
        for kind, label in ADD_ACTIONS:
            menu.addAction(label, lambda k=kind: self.add_light(k))
        self.add_button.setMenu(menu)
        self.message = QLabel(wordWrap=True)
        self.message.hide()
        box = QVBoxLayout(self)
        box.setContentsMargins(0, 0, 0, 0)
        box.addWidget(self.add_button)
        box.addWidget(self.message)
        self._editors_box = QVBoxLayout()
        box.addLayout(self._editors_box)
        box.addStretch(1)
        self._editors: dict[int, QtLightEditor] = {}  # index in model.sources -> its box, in order
        model.events.sources.connect(self._on_sources)
        self._on_sources()

    # ------------------------------------------------------------------ queries (tests, scripting)
    def light_count(self) -> int:
        """How many lights the dock shows boxes for (every light but environments)."""
        return len(self._editors)

    def editor(self, i: int) -> QtLightEditor:
        """The box of light ``i`` of ``model.sources`` (KeyError for an environment: no box)."""
        return self._editors[i]

    def controls(self, i: int) -> tuple:
        """The azimuth and elevation sliders and the intensity box of light ``i``."""
        e = self._editors[i]
        return e.azimuth, e.elevation, e.intensity

    # ------------------------------------------------------------------ user actions
    def add_light(self, kind: str) -> None:
        """What the "Add light" menu's ``kind`` entry does."""
        self._commit(lambda sources: E.added(sources, kind, self.bounds()))

    def remove_light(self, i: int) -> None:
        """What light ``i``'s "Remove" does."""
        self._commit(lambda sources: E.removed(sources, i))

    def set_direction(self, i: int, azimuth: float, elevation: float) -> None:
        """What moving light i's sliders does (tests, scripting)."""
        e = self._editors[i]
        with signals_blocked(e.azimuth):
            e.azimuth.setValue(int(round(azimuth)))
        e.elevation.setValue(int(round(elevation)))

    def _edited(self, i: int, spec) -> None:
        self._commit(lambda sources: E.replaced(sources, i, spec))

    def _commit(self, change) -> None:
        """Set ``change(sources)`` as the model's one new value; a refusal is shown, not set."""
        try:
            sources = change(self.model.sources)
        except ValueError as exc:
            self._show_message(str(exc))
            self._sync()  # back to what the model holds
            return
        self._show_message("")
        self.model.sources = sources

    def _show_message(self, text: str) -> None:
        self.message.setText(text)
        self.message.setVisible(bool(text))

    # ------------------------------------------------------------------ model -> widgets
    def _on_sources(self, *_) -> None:
        shown = tuple((i, light.kind) for i, light in enumerate(self.model.sources)
                      if light.kind != "environment")
        if shown != tuple((i, e.kind) for i, e in self._editors.items()):
            self._rebuild(shown)
        self._sync()

    def _rebuild(self, shown) -> None:
        for e in self._editors.values():
            self._editors_box.removeWidget(e)
            e.deleteLater()  # possibly from inside its own Remove button's signal
        self._editors = {}
        for i, kind in shown:
            e = QtLightEditor(i, kind, self)
            e.edited.connect(lambda spec, i=i: self._edited(i, spec))
            e.remove_clicked.connect(lambda i=i: self.remove_light(i))
            self._editors_box.addWidget(e)
            self._editors[i] = e

    def _sync(self, *_) -> None:
        sources = self.model.sources
        groups, removable = E.light_groups(sources), E.can_remove(sources)  # an environment counts
        for i, e in self._editors.items():
            e.show_spec(sources[i], groups, removable)

    def disconnect_model(self):
        self.model.events.sources.disconnect(self._on_sources)
