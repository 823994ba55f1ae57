"""Camera protocol, SimCamera signal and noise model, adapters on fake backends."""

from __future__ import annotations

import numpy as np
import pytest

from rig.drivers.camera import Camera, DcamCamera, MicroManagerCamera, TriggerMode
from rig.errors import RigError
from rig.sim.samples import LambertSample
from rig.sim.sim_camera import SimCamera

SHAPE = (48, 64)
EXPOSURE_S = 0.05
#: mean over a frame of 3072 pixels: 4 standard errors of the shot + read noise
MEAN_TOL_SIGMAS = 4.0


def camera(world, reflectance=1.0, **kw) -> SimCamera:
    world.sample = LambertSample(reflectance)
    cam = SimCamera(world, sensor_shape=SHAPE, **kw)
    cam.exposure_s = EXPOSURE_S
    return cam


def expected_adu(cam: SimCamera, band_signal: float) -> float:
    electrons = band_signal * cam.full_well_e / cam.reference_exposure_s * cam.exposure_s
    electrons += cam.dark_e_per_s * cam.exposure_s
    return electrons * cam.gain / cam.e_per_adu + cam.bias_adu


def test_sim_camera_is_a_camera(world):
    assert isinstance(camera(world), Camera)


def test_white_at_normal_incidence_gives_the_band_model_signal(world):
    cam = camera(world, 1.0)
    frame, meta = cam.acquire()
    assert frame.dtype == np.uint16 and frame.shape == SHAPE
    # a white diffuser gives 0.5 of full scale per band at the reference exposure (H scaling)
    mean = expected_adu(cam, 0.5)
    sigma = np.sqrt(mean * cam.e_per_adu + cam.read_noise_e**2) / cam.e_per_adu
    assert abs(frame.mean() - mean) < MEAN_TOL_SIGMAS * sigma / np.sqrt(frame.size)
    assert meta["exposure_s"] == EXPOSURE_S and meta["bit_depth"] == 12
    assert meta["filter_slot"] == 1 and meta["saturation_adu"] == 4095


def test_noise_is_shot_plus_read_noise(world):
    cam = camera(world, 1.0)
    frame, _ = cam.acquire()
    electrons = (expected_adu(cam, 0.5) - cam.bias_adu) * cam.e_per_adu
    var_adu = (electrons + cam.read_noise_e**2) / cam.e_per_adu**2 + 1 / 12  # + rounding
    assert frame.astype(float).var() == pytest.approx(var_adu, rel=0.1)


def test_signal_follows_cos_theta_i(world):
    cam = camera(world, 0.8)
    world.set_stage("arm", 60.0)  # light 60 degrees from the camera, sample facing the camera
    frame, meta = cam.acquire()
    assert np.degrees(world.local_angles()[0]) == pytest.approx(60.0)
    assert frame.mean() == pytest.approx(expected_adu(cam, 0.5 * 0.8 * 0.5), rel=0.01)
    assert meta["stage_deg"]["arm"] == 60.0


def test_filter_slot_selects_band_and_empty_slots_are_dark(world):
    from rig.sim.samples import sample_from_spec

    cam = camera(world)
    world.sample = sample_from_spec("red-satin")
    world.set_stage("arm", 30.0)
    world.set_filter(2)
    blue = cam.acquire()[0].mean()
    world.set_filter(15)
    red = cam.acquire()[0].mean()
    assert red > 3 * (blue - cam.bias_adu) + cam.bias_adu
    world.set_filter(17)  # no band behind this slot
    assert world.band_signal() == 0.0


def test_saturation_clips_at_12_bits(world):
    cam = camera(world, 1.0)
    cam.exposure_s = 10.0
    frame, _ = cam.acquire()
    assert frame.max() <= 4095 and np.all(frame == frame.max())


def test_dark_frame_is_bias_plus_dark_current(world):
    cam = camera(world, 1.0)
    frame, meta = cam.acquire(dark=True)
    assert meta["dark"]
    assert frame.mean() == pytest.approx(expected_adu(cam, 0.0), abs=0.5)


def test_seeded_frames_repeat(world):
    a = camera(world, seed=3).acquire()[0]
    b = camera(world, seed=3).acquire()[0]
    np.testing.assert_array_equal(a, b)


def test_roi_and_binning(world):
    cam = camera(world, 0.5)
    cam.binning = 2
    cam.roi = (8, 4, 32, 16)
    frame, meta = cam.acquire()
    assert frame.shape == (8, 16) and meta["roi"] == (8, 4, 32, 16)
    unbinned = camera(world, 0.5)
    electrons_binned = (frame.mean() - cam.bias_adu) * cam.e_per_adu
    electrons_one = (unbinned.acquire()[0].mean() - cam.bias_adu) * cam.e_per_adu
    assert electrons_binned == pytest.approx(4 * electrons_one, rel=0.02)


@pytest.mark.parametrize("roi", [(0, 0, 65, 10), (-1, 0, 4, 4), (60, 40, 8, 16)])
def test_bad_roi_raises(world, roi):
    with pytest.raises(RigError):
        camera(world).roi = roi


def test_exposure_takes_simulated_time(world):
    cam = camera(world)
    t0 = world.clock.now()
    cam.acquire()
    assert world.clock.now() - t0 >= world.timing.exposure_time(EXPOSURE_S)


def test_external_trigger_is_refused(world):
    cam = camera(world)
    cam.trigger = TriggerMode.EXTERNAL
    with pytest.raises(RigError):
        cam.acquire()


# -- adapters on fake backends ---------------------------------------------------------------

class FakeDcam:
    def __init__(self):
        self.exposure, self.roi, self.mode = 0.1, (0, 1344, 0, 1024, 1, 1), None

    def get_detector_size(self):
        return 1344, 1024

    def get_attribute_value(self, name, default=None):
        return 12 if name == "BIT PER CHANNEL" else default

    def get_exposure(self):
        return self.exposure

    def set_exposure(self, t):
        self.exposure = t

    def get_roi(self):
        return self.roi

    def set_roi(self, *roi):
        self.roi = roi

    def set_trigger_mode(self, mode):
        self.mode = mode

    def snap(self):
        x0, x1, y0, y1, hb, vb = self.roi
        return np.full(((y1 - y0) // vb, (x1 - x0) // hb), 7, dtype=np.uint16)

    def close(self):
        pass


def test_dcam_adapter_maps_settings():
    cam = DcamCamera(FakeDcam())
    cam.exposure_s = 0.25
    cam.binning = 2
    cam.roi = (10, 20, 100, 50)
    frame, meta = cam.acquire()
    assert cam.cam.roi == (10, 110, 20, 70, 2, 2) and cam.cam.mode == "int"
    assert frame.shape == (25, 50) and meta["exposure_s"] == 0.25 and meta["bit_depth"] == 12
    with pytest.raises(RigError, match="shutter"):
        cam.acquire(dark=True)
    calls = []
    cam.shutter = calls.append
    cam.acquire(dark=True)
    assert calls == [False, True]


class FakeCore:
    def __init__(self):
        self.props, self.exposure_ms, self.roi = {"Binning": "1x1"}, 10.0, [0, 0, 640, 480]

    def getImageHeight(self):
        return 480

    def getImageWidth(self):
        return 640

    def getImageBitDepth(self):
        return 12

    def getExposure(self):
        return self.exposure_ms

    def setExposure(self, ms):
        self.exposure_ms = ms

    def getROI(self):
        return self.roi

    def setROI(self, *roi):
        self.roi = list(roi)

    def getCameraDevice(self):
        return "Cam"

    def getProperty(self, dev, name):
        return self.props[name]

    def setProperty(self, dev, name, value):
        self.props[name] = value

    def snapImage(self):
        pass

    def getImage(self):
        return np.zeros((self.roi[3], self.roi[2]), dtype=np.uint16)

    def reset(self):
        pass


def test_micromanager_adapter_maps_settings():
    cam = MicroManagerCamera(FakeCore())
    cam.exposure_s = 0.02
    cam.binning = 2
    cam.roi = (0, 0, 64, 32)
    frame, meta = cam.acquire()
    assert cam.core.exposure_ms == pytest.approx(20.0) and cam.core.props["Binning"] == "2x2"
    assert frame.shape == (32, 64) and meta["binning"] == 2


@pytest.mark.parametrize("module, adapter, message", [
    ("pylablib", DcamCamera, "pylablib"), ("pymmcore_plus", MicroManagerCamera, "pymmcore-plus")])
def test_adapters_without_library_raise_rig_error(module, adapter, message):
    try:
        __import__(module)
    except ImportError:
        with pytest.raises(RigError, match=message):
            adapter()
    else:
        pytest.skip(f"{module} installed: opening it needs the hardware")
