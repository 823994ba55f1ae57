"""The ``Camera`` protocol and adapters for real cameras (import-guarded).

Every camera (simulated: the simulator's ``SimCamera``; Hamamatsu DCAM through
pylablib: :class:`DcamCamera`; anything Micro-Manager drives through pymmcore-plus:
:class:`MicroManagerCamera`) has the same settings and one call,
``acquire() -> (frame uint16 (h, w), metadata dict)``.
"""

from __future__ import annotations

import time
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rig.errors import RigError


class TriggerMode(StrEnum):
    INTERNAL = "internal"
    SOFTWARE = "software"
    EXTERNAL = "external"


@runtime_checkable
class Camera(Protocol):
    """A monochrome scientific camera.

    Attributes
    ----------
    exposure_s : float, exposure time (s).
    gain : float, analogue gain factor (1 = native conversion).
    roi : (x, y, width, height) in unbinned sensor pixels.
    binning : int, square binning factor.
    bit_depth : int (read only), ADC depth; frames are uint16 whatever the depth.
    trigger : TriggerMode.
    sensor_shape : (height, width) in unbinned pixels (read only).
    """

    exposure_s: float
    gain: float
    roi: tuple[int, int, int, int]
    binning: int
    trigger: TriggerMode

    @property
    def bit_depth(self) -> int: ...

    @property
    def sensor_shape(self) -> tuple[int, int]: ...

    def acquire(self, *, dark: bool = False) -> tuple[np.ndarray, dict[str, Any]]:
        """One frame (h, w) uint16 and its metadata (exposure_s, gain, roi, binning,
        bit_depth, saturation_adu, timestamp, frame_index, dark). ``dark=True`` takes the
        frame with the light blocked (lamp shutter; cameras without one raise)."""

    def close(self) -> None: ...


def check_roi(roi, sensor_shape: tuple[int, int], binning: int) -> tuple[int, int, int, int]:
    """Validate an ROI (x, y, w, h) against the sensor and binning; returns it as ints."""
    x, y, w, h = (int(v) for v in roi)
    height, width = sensor_shape
    if binning < 1 or w < binning or h < binning or x < 0 or y < 0 \
            or x + w > width or y + h > height:
        raise RigError(f"ROI {roi} with binning {binning} outside sensor {width}x{height}")
    return x, y, w, h


class _AdapterBase:
    """Settings bookkeeping shared by the real-camera adapters."""

    shutter = None  # callable(open: bool) of a lamp shutter, for dark frames

    def _metadata(self, dark: bool) -> dict[str, Any]:
        self._index = getattr(self, "_index", -1) + 1
        return {"exposure_s": self.exposure_s, "gain": self.gain, "roi": self.roi,
                "binning": self.binning, "bit_depth": self.bit_depth,
                "saturation_adu": 2**self.bit_depth - 1, "timestamp": time.time(),
                "frame_index": self._index, "dark": dark, "trigger": self.trigger.value}

    def _dark(self, dark: bool, grab):
        if not dark:
            return grab()
        if self.shutter is None:
            raise RigError(f"{type(self).__name__}: dark frame needs a lamp shutter (set .shutter)")
        self.shutter(False)
        try:
            return grab()
        finally:
            self.shutter(True)


class DcamCamera(_AdapterBase):
    """Hamamatsu camera through ``pylablib.devices.DCAM.DCAMCamera`` (injected or opened)."""

    def __init__(self, cam=None, idx: int = 0):
        if cam is None:
            try:
                from pylablib.devices import DCAM
            except ImportError as exc:
                raise RigError("DcamCamera needs pylablib (pip install pylablib)") from exc
            cam = DCAM.DCAMCamera(idx=idx)
        self.cam = cam
        self.trigger = TriggerMode.INTERNAL
        self.gain = 1.0

    @property
    def sensor_shape(self) -> tuple[int, int]:
        w, h = self.cam.get_detector_size()
        return int(h), int(w)

    @property
    def bit_depth(self) -> int:
        return int(self.cam.get_attribute_value("BIT PER CHANNEL", default=16))

    @property
    def exposure_s(self) -> float:
        return float(self.cam.get_exposure())

    @exposure_s.setter
    def exposure_s(self, value: float) -> None:
        self.cam.set_exposure(float(value))

    @property
    def roi(self) -> tuple[int, int, int, int]:
        x0, x1, y0, y1, _, _ = self.cam.get_roi()
        return int(x0), int(y0), int(x1 - x0), int(y1 - y0)

    @roi.setter
    def roi(self, value) -> None:
        x, y, w, h = check_roi(value, self.sensor_shape, self.binning)
        self.cam.set_roi(x, x + w, y, y + h, self.binning, self.binning)

    @property
    def binning(self) -> int:
        return int(self.cam.get_roi()[4])

    @binning.setter
    def binning(self, value: int) -> None:
        x0, x1, y0, y1, _, _ = self.cam.get_roi()
        self.cam.set_roi(x0, x1, y0, y1, int(value), int(value))

    def acquire(self, *, dark: bool = False):
        mode = {"internal": "int", "software": "software", "external": "ext"}[self.trigger.value]
        self.cam.set_trigger_mode(mode)
        frame = self._dark(dark, self.cam.snap)
        return np.asarray(frame, dtype=np.uint16), self._metadata(dark)

    def close(self) -> None:
        self.cam.close()


class MicroManagerCamera(_AdapterBase):
    """Any Micro-Manager camera through ``pymmcore_plus.CMMCorePlus`` (injected or created)."""

    def __init__(self, core=None, config: str | None = None):
        if core is None:
            try:
                from pymmcore_plus import CMMCorePlus
            except ImportError as exc:
                raise RigError("MicroManagerCamera needs pymmcore-plus") from exc
            core = CMMCorePlus()
            core.loadSystemConfiguration(config) if config else core.loadSystemConfiguration()
        self.core = core
        self.trigger = TriggerMode.SOFTWARE
        self.gain = 1.0

    @property
    def sensor_shape(self) -> tuple[int, int]:
        return int(self.core.getImageHeight()), int(self.core.getImageWidth())

    @property
    def bit_depth(self) -> int:
        return int(self.core.getImageBitDepth())

    @property
    def exposure_s(self) -> float:
        return float(self.core.getExposure()) / 1000.0

    @exposure_s.setter
    def exposure_s(self, value: float) -> None:
        self.core.setExposure(float(value) * 1000.0)

    @property
    def roi(self) -> tuple[int, int, int, int]:
        return tuple(int(v) for v in self.core.getROI())

    @roi.setter
    def roi(self, value) -> None:
        x, y, w, h = check_roi(value, self.sensor_shape, self.binning)
        self.core.setROI(x, y, w, h)

    @property
    def binning(self) -> int:
        cam = self.core.getCameraDevice()
        return int(str(self.core.getProperty(cam, "Binning")).split("x")[0])

    @binning.setter
    def binning(self, value: int) -> None:
        cam = self.core.getCameraDevice()
        self.core.setProperty(cam, "Binning", f"{int(value)}x{int(value)}")

    def acquire(self, *, dark: bool = False):
        def grab():
            self.core.snapImage()
            return self.core.getImage()
        frame = self._dark(dark, grab)
        return np.asarray(frame, dtype=np.uint16), self._metadata(dark)

    def close(self) -> None:
        self.core.reset()
