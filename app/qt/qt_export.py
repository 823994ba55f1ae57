"""File ▸ Export in the GUI: the save dialog (it starts in the last export folder), the
export-size dialog (PNG and EXR at any size) and the progress dialog of a running export.

The export itself runs in the render worker (:meth:`app.qt.qt_session.Session.export`,
:func:`app.qt.exports.export`): the GUI thread only shows its progress, and Cancel sets
the flag the worker checks between passes and before the files are renamed into place.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFormLayout,
    QProgressDialog,
    QSpinBox,
)

from app.core.export_job import MAX_SIDE, ExportCancelled, Progress
from app.qt import exports

#: QSettings key of the folder the last export went to
LAST_FOLDER = "export/last_folder"
#: label -> (width, height) of the size presets (the viewport's size comes first)
PRESETS = {"1280×720 (HD)": (1280, 720), "1920×1080 (Full HD)": (1920, 1080),
           "2560×1440 (QHD)": (2560, 1440), "3840×2160 (4K UHD)": (3840, 2160),
           "1600×1200 (UXGA)": (1600, 1200)}
#: progress bar steps (QProgressDialog takes ints)
STEPS = 1000


def start_path(qsettings, name: str) -> str:
    """``name`` in the folder of the last export (the home folder before the first)."""
    folder = qsettings.value(LAST_FOLDER, "") or str(Path.home())
    return str(Path(folder) / name)


def remember_folder(qsettings, path) -> None:
    qsettings.setValue(LAST_FOLDER, str(Path(path).parent))
    qsettings.sync()


class ExportSizeDialog(QDialog):
    """Width and height in pixels (default: the viewport's), with presets."""

    def __init__(self, default: tuple[int, int], parent=None):
        super().__init__(parent)
        self.setWindowTitle("Export size")
        self.preset = QComboBox()
        self.presets = {f"Viewport ({default[0]}×{default[1]})": tuple(default), **PRESETS}
        self.preset.addItems(list(self.presets))
        self.width_box, self.height_box = QSpinBox(), QSpinBox()
        for box, value in ((self.width_box, default[0]), (self.height_box, default[1])):
            box.setRange(1, MAX_SIDE)
            box.setSuffix(" px")
            box.setValue(int(value))
        buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel)
        form = QFormLayout(self)
        form.addRow("Preset", self.preset)
        form.addRow("Width", self.width_box)
        form.addRow("Height", self.height_box)
        form.addRow(buttons)
        self.preset.currentTextChanged.connect(self.choose)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)

    def choose(self, label: str) -> None:
        w, h = self.presets[label]
        self.width_box.setValue(w)
        self.height_box.setValue(h)

    def chosen(self) -> tuple[int, int]:
        """The chosen (width, height) in pixels."""
        return self.width_box.value(), self.height_box.value()


def ask_export_size(parent, default: tuple[int, int]) -> tuple[int, int] | None:
    """The modal export-size question; None when cancelled."""
    dialog = ExportSizeDialog(default, parent)
    try:
        return dialog.chosen() if dialog.exec() == QDialog.Accepted else None
    finally:
        dialog.deleteLater()


class _ExportTask(QObject):
    """One export's progress dialog; ``progressed`` is emitted in the worker (queued here)."""

    progressed = Signal(float)

    def __init__(self, parent_widget, name: str):
        super().__init__(parent_widget)
        self.progress = Progress(self.progressed.emit)
        self.dialog = QProgressDialog(f"Exporting {name}…", "Cancel", 0, STEPS, parent_widget)
        self.dialog.setWindowTitle("Export")
        self.dialog.setWindowModality(Qt.WindowModal)
        self.dialog.setMinimumDuration(300)  # a quick export shows no dialog
        self.dialog.setAutoClose(False)
        self.dialog.setAutoReset(False)
        self.dialog.canceled.connect(self.progress.cancel)
        self.progressed.connect(self._show)
        self.dialog.setValue(0)

    def _show(self, fraction: float) -> None:
        if self.dialog is not None:
            self.dialog.setValue(int(fraction * (STEPS - 1)))  # full only when written

    def end(self) -> None:
        self.dialog.canceled.disconnect(self.progress.cancel)
        self.dialog.close()
        self.dialog.deleteLater()
        self.dialog = None
        self.deleteLater()


class ExportRunner(QObject):
    """Starts exports in the session's worker, each with its progress dialog.

    ``say(text)``: where a cancelled export is reported (the status bar).
    """

    def __init__(self, session, parent_widget, say=None):
        super().__init__(parent_widget)
        self.session, self._parent, self._say = session, parent_widget, say or (lambda _t: None)
        self.running: list[_ExportTask] = []

    def start(self, kind: str, path, size=None) -> Progress:
        """Export ``kind`` to ``path`` (at ``size`` px for PNG/EXR); returns its progress (cancel)."""
        task = _ExportTask(self._parent, Path(path).name)
        self.running.append(task)

        def ended(exc) -> None:
            self.running.remove(task)
            task.end()
            if isinstance(exc, ExportCancelled):
                self._say(f"export of {Path(path).name} cancelled: nothing written")

        self.session.export(kind, path, size=size, progress=task.progress, ended=ended)
        return task.progress


def export_dialog(window, kind: str) -> None:
    """File ▸ Export ▸ ``kind``: file name, then (PNG, EXR) the size, then the export."""
    label, filt, suffix, _ = exports.EXPORTERS[kind]
    path = window._choose_file("save", label.rstrip("…"), start_path(window.qsettings, "view" + suffix),
                               filt)
    if not path:
        return
    remember_folder(window.qsettings, path)
    size = None
    if kind in exports.SIZED:
        size = window.ask_export_size(tuple(window.viewport.pixel_size()))
        if size is None:
            return
    window.export(kind, path, size)
