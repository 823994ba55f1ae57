"""Labelled form rows and combos of (label, data) pairs: the pieces the dock panels share.

A panel lists its rows as ``(label, widget or layout)`` pairs and its choices as
``(label, data)`` pairs; these helpers build the Qt objects from those lists, so a panel's
layout reads as the data it is.
"""

from __future__ import annotations

from PySide6.QtWidgets import QComboBox, QFormLayout


def data_combo(items) -> QComboBox:
    """A combo box of ``items``, (label, data) pairs, as wide as its longest label needs."""
    combo = QComboBox()
    combo.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
    for label, data in items:
        combo.addItem(label, data)
    return combo


def form_rows(rows) -> QFormLayout:
    """A form of ``rows``: (label, widget or layout) pairs, top to bottom."""
    form = QFormLayout()
    for label, field in rows:
        form.addRow(label, field)
    return form
