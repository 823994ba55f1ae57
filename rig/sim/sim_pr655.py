"""Simulated Photo Research PR-655 / PR-670 spectroradiometer in remote mode.

``PHOTO`` (five characters, no terminator) enters remote mode and answers
`` REMOTE MODE`` CR LF; outside remote mode every other byte is ignored, as on the
instrument. In remote mode commands end with CR (LF tolerated): ``M5`` measures and sends
the spectrum, ``D5`` re-sends the last one, ``D111`` the model, ``D110`` the serial
number, ``Q`` (no terminator needed) leaves remote mode without a reply. A spectral
reply is a header ``qqqqq,U,w.wwwe+eee,i.iiie-ee,p.pppe-ee`` (status, units code 1 =
W sr⁻¹ m⁻² nm⁻¹, peak wavelength, integrated radiance, integrated photon radiance) and
one ``wavelength,value`` line per sample; a failed measurement sends the header only.
The radiance seen is :meth:`SimWorld.radiance` plus seeded noise.
"""

from __future__ import annotations

import numpy as np

from rig.sim.pty import SimDevice
from rig.sim.world import SimWorld

MODELS = {"PR-655": 4.0, "PR-670": 2.0}  # 380-780 nm sampling step (nm)
OK, SYNC_LOST, LOW_LIGHT, OVERLOAD = 0, 8, 18, 19
SOFTWARE_ERROR, INVALID_COMMAND = 13, 901  # 901: simulator convention for unknown commands
LOW_LIGHT_LEVEL, OVERLOAD_LEVEL = 1e-7, 10.0   # peak radiance limits, W sr⁻¹ m⁻² nm⁻¹
PHOTON_PER_WATT_NM = 5.03e15  # photons s⁻¹ per W at 1 nm: λ / (h c)


def exp3(x: float) -> str:
    """Scientific notation with a three-digit exponent: 6.480e+002."""
    if x == 0:
        return "0.000e+000"
    e = int(np.floor(np.log10(abs(x))))
    m = x / 10.0**e
    if round(abs(m), 3) >= 10.0:
        m, e = m / 10.0, e + 1
    return f"{m:.3f}e{e:+04d}"


class SimPR655(SimDevice):
    """PR-655 (4 nm) or PR-670 (2 nm) looking at the world's sample.

    Parameters
    ----------
    world : SimWorld
    model : "PR-655" or "PR-670".
    noise : relative noise (standard deviation) of each spectral value.
    floor : absolute noise (W sr⁻¹ m⁻² nm⁻¹).
    seed : noise seed.
    """

    terminators = b"\r\n"

    def __init__(self, world: SimWorld, model: str = "PR-655", noise: float = 0.003,
                 floor: float = 2e-7, seed: int = 0, serial_number: str = "65510001"):
        super().__init__()
        if model not in MODELS:
            raise ValueError(f"model must be one of {sorted(MODELS)}, got {model!r}")
        self.world, self.model, self.noise, self.floor = world, model, noise, floor
        self.serial_number = serial_number
        self.wavelengths = np.arange(380.0, 780.0 + 1e-9, MODELS[model])
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self.remote = False
        self._parse_remote = False  # the parser runs ahead of execution within one read
        self.last: tuple[int, np.ndarray] | None = None
        self.measurements = 0
        world.lamp_spd(self.wavelengths)  # warm the lamp spectrum before serving

    def feed(self, data: bytes) -> list[str]:
        """Remote mode starts on the bytes ``PHOTO``, ends on ``Q``; else lines end with CR."""
        self._buffer += data
        commands: list[str] = []
        while True:
            if not self._parse_remote:
                i = self._buffer.find(b"PHOTO")
                if i < 0:
                    self._buffer = self._buffer[-4:]  # ignored, but keep a split "PHO|TO"
                    return commands
                self._buffer = self._buffer[i + 5:]
                commands.append("PHOTO")
                self._parse_remote = True
                continue
            stripped = self._buffer.lstrip(b"\r\n")
            if stripped.startswith(b"PHOTO"):  # re-sent by a host that lost track: answered
                self._buffer = stripped[5:]
                commands.append("PHOTO")
                continue
            if stripped[:1] == b"Q":
                self._buffer = stripped[1:]
                self._parse_remote = False
                commands.append("Q")
                continue
            before = len(commands)
            commands += super().feed(b"")
            if len(commands) == before:
                return commands

    def reject(self, command: str) -> bytes:
        if command == "PHOTO":
            self.remote = self._parse_remote = False
            return b""
        return self._header(SYNC_LOST if command == "M5" else SOFTWARE_ERROR)

    def handle(self, command: str) -> bytes:
        cmd = command.strip()
        if cmd == "PHOTO":
            self.remote = True
            return b" REMOTE MODE\r\n"
        if cmd == "Q":
            self.remote = False
            return b""
        if not self.remote:
            return b""  # outside remote mode the instrument ignores the port
        if cmd == "M5":
            self.last = self._measure()
            return self._spectral(*self.last)
        if cmd == "D5":
            return self._spectral(*self.last) if self.last else self._header(SOFTWARE_ERROR)
        if cmd == "D111":
            return f"{OK:05d},{self.model}\r\n".encode()
        if cmd == "D110":
            return f"{OK:05d},{self.serial_number}\r\n".encode()
        return self._header(INVALID_COMMAND)

    def _measure(self) -> tuple[int, np.ndarray]:
        start = self.world.clock.now()
        clean = self.world.radiance(self.wavelengths)
        peak = float(clean.max()) if clean.size else 0.0
        t = self.world.timing
        self.world.clock.sleep(t.spectro_time(t.spectro_integration(peak)))
        self.measurements += 1
        if peak < LOW_LIGHT_LEVEL:
            return LOW_LIGHT, clean
        if peak > OVERLOAD_LEVEL:
            return OVERLOAD, clean
        rng = self._noise_rng(start)
        noisy = clean * (1 + self.noise * rng.standard_normal(clean.shape))
        return OK, noisy + self.floor * rng.standard_normal(clean.shape)

    def _noise_rng(self, t: float) -> np.random.Generator:
        """The noise of a reading taken at simulated time ``t``.

        On a virtual clock the noise is keyed by (seed, t): a resumed run re-reads each pose
        at the same simulated time as an uninterrupted one (the runner restores the clock),
        so it gets the same noise and the same material, bit for bit. On a real-time clock
        the times are not reproducible anyway: one seeded stream.
        """
        if not self.world.clock.virtual:
            return self.rng
        us = int(round(t * 1e6))
        return np.random.default_rng([self.seed & 0xFFFFFFFF, us & 0xFFFFFFFF, us >> 32])

    def _header(self, status: int, values: np.ndarray | None = None) -> bytes:
        if values is None or status != OK:
            return f"{status:05d},1,{exp3(0)},0.000e+00,0.000e+00\r\n".encode()
        step = MODELS[self.model]
        peak_nm = float(self.wavelengths[int(np.argmax(values))])
        integrated = float(values.sum() * step)
        photon = float((values * self.wavelengths).sum() * step * PHOTON_PER_WATT_NM)
        return f"{status:05d},1,{exp3(peak_nm)},{integrated:.3e},{photon:.3e}\r\n".encode()

    def _spectral(self, status: int, values: np.ndarray) -> bytes:
        head = self._header(status, values)
        if status != OK:
            return head
        body = "".join(f"{int(w)},{v:.4e}\r\n" for w, v in zip(self.wavelengths, values,
                                                              strict=True))
        return head + body.encode()

    def reset_input(self) -> None:
        """A power cycle / reconnect leaves remote mode."""
        super().reset_input()
        self.remote = self._parse_remote = False
