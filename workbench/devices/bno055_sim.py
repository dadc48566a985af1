"""A BNO055 on a pseudo-terminal: try the whole live chain without the hardware.

`Bno055Simulator` opens a pty and answers on it like the chip does over UART (``protocol="uart"``:
CHIP_ID, page and mode registers with their switch delays, the quaternion, calibration levels that
rise as if the wearer were calibrating, the offsets), or prints text lines like an Adafruit sketch
(``protocol="text"``). The orientation follows a path: a function of time, or recorded readings
replayed. Answers are paced at the baud rate's speed. Faults can be injected: bursts of ``EE 07``,
garbage bytes, a garbled line (as at a wrong baud rate), stalls, and the device vanishing and coming
back (``port`` is a symlink that stays the same across its returns, like a udev name).
"""

from __future__ import annotations

import os
import time

import numpy as np

from ..core.engine.background import Background
from ..core.errors import SensorError
from .bno055 import CHIP_ID, MODES, OFFSETS_LENGTH, QUAT_SCALE, REGISTERS, euler_to_quat, quat_to_heading_roll_pitch
from .pty_port import PtyPort

__all__ = ["Bno055Simulator", "replay", "sweep"]

TEXT_FORMATS = ("xyz", "orientation", "quaternion")
#: the simulator answers on a pseudo-terminal, which macOS and Linux have and Windows does not
AVAILABLE = os.name == "posix"
NOT_AVAILABLE = (
    "the simulated sensor answers on a pseudo-terminal, which Windows does not have (macOS and Linux do): "
    "plug in a sensor and choose its port (COM3, say)"
)


def sweep(period: float = 8.0, elevation: float = 30.0):
    """A path: the wearer turns once around every ``period`` seconds while the sensor's pointing axis (+X)
    rocks ±``elevation``° up and down (a tilt about its Y axis, which the chip calls roll)."""

    def orientation(t: float) -> np.ndarray:
        return euler_to_quat(360.0 * t / period % 360.0, -elevation * np.sin(2 * np.pi * t / period), 0.0)

    return orientation


def replay(readings):
    """A path from recorded ``(t, quat)`` pairs, held between them and looped."""
    times = np.array([t for t, _ in readings], dtype=float)
    quats = np.array([q for _, q in readings], dtype=float)
    span = times[-1] - times[0] if len(times) > 1 else 1.0

    def orientation(t: float) -> np.ndarray:
        i = np.searchsorted(times, times[0] + t % span, side="right") - 1
        return quats[max(i, 0)]

    return orientation


class Bno055Simulator(Background):
    """A simulated sensor on a pty; ``port`` is the path to give the client.

    ``orientation``: a function of seconds since start → quaternion (w, x, y, z), or a list of
    ``(t, quat)`` to replay; default `sweep()`. ``text_rate``: lines per second in text mode.
    """

    thread_name = "bno055-sim"

    def __init__(
        self,
        orientation=None,
        protocol: str = "uart",
        text_format: str = "xyz",
        baud: int = 115200,
        text_rate: float = 100.0,
        calibration_seconds: float = 2.0,
        seed: int = 0,
    ):
        if not AVAILABLE:
            raise SensorError(NOT_AVAILABLE)
        if protocol not in ("uart", "text"):
            raise SensorError(f"protocol must be 'uart' or 'text', got {protocol!r}")
        if text_format not in TEXT_FORMATS:
            raise SensorError(f"text format must be one of {', '.join(TEXT_FORMATS)}, got {text_format!r}")
        self.orientation = orientation if callable(orientation) else replay(orientation) if orientation is not None else sweep()
        self.protocol, self.text_format, self.baud, self.text_rate = protocol, text_format, baud, text_rate
        self.calibration_seconds = calibration_seconds
        self._rng = np.random.default_rng(seed)
        self._line = PtyPort("ttyBNO055")
        self.port = self._line.path
        self.registers = bytearray(0x80)
        self.registers[REGISTERS["CHIP_ID"]] = CHIP_ID
        self.registers[REGISTERS["OFFSETS"] : REGISTERS["OFFSETS"] + OFFSETS_LENGTH] = bytes(range(1, OFFSETS_LENGTH + 1))
        self._overruns = 0  # EE 07 answers still to give
        self._stall_until = 0.0
        self._garble_until = 0.0
        super().__init__()
        self.requests = 0
        self._started = time.monotonic()

    # ---- life cycle ----
    def _starting(self) -> None:
        self._started = time.monotonic()
        self._line.plug()

    def _stopped(self) -> None:
        self._line.unplug()

    # ---- faults ----
    def overrun(self, count: int) -> None:
        """Answer the next ``count`` requests with EE 07 (bus over-run)."""
        self._overruns += count

    def garbage(self, n: int = 64) -> None:
        """Write ``n`` random bytes onto the line now."""
        self._write(self._rng.integers(0, 256, n, dtype=np.uint8).tobytes())

    def garble(self, seconds: float) -> None:
        """For ``seconds``, every answer or line comes out as random bytes (as at a wrong baud rate)."""
        self._garble_until = time.monotonic() + seconds

    def stall(self, seconds: float) -> None:
        """Stop answering (or printing) for ``seconds``."""
        self._stall_until = time.monotonic() + seconds

    def disappear(self) -> None:
        """The device is unplugged: the pty and its name go away."""
        self._line.unplug()

    def reappear(self) -> None:
        """Plugged in again: a new pty behind the same name, the chip back in CONFIG mode."""
        self.registers[REGISTERS["OPR_MODE"]] = MODES["CONFIG"]
        self._line.plug()

    # ---- the chip ----
    def now(self) -> float:
        return time.monotonic() - self._started

    def quaternion(self) -> np.ndarray:
        q = np.asarray(self.orientation(self.now()), dtype=np.float64)
        return q / np.linalg.norm(q)

    def calibration(self) -> tuple[int, int, int, int]:
        level = int(min(3, 4 * self.now() / max(self.calibration_seconds, 1e-6)))
        return (level, 3, min(level + 1, 3), level)

    def _refresh(self) -> None:
        """Output registers as the chip would show them now (zero in CONFIG mode)."""
        fusing = self.registers[REGISTERS["OPR_MODE"]] != MODES["CONFIG"]
        q = np.round(self.quaternion() * QUAT_SCALE).astype("<i2") if fusing else np.zeros(4, "<i2")
        self.registers[REGISTERS["QUA_DATA"] : REGISTERS["QUA_DATA"] + 8] = q.tobytes()
        s, g, a, m = self.calibration() if fusing else (0, 0, 0, 0)
        self.registers[REGISTERS["CALIB_STAT"]] = (s << 6) | (g << 4) | (a << 2) | m

    def answer(self, request: bytes) -> tuple[bytes, int]:
        """The answer to the request at the start of ``request`` and how many bytes it used (0: wait for more)."""
        if request[0] != 0xAA:
            return bytes([0xEE, 0x06]), 1
        if len(request) < 4:
            return b"", 0
        write, register, length = request[1] == 0x00, request[2], request[3]
        if write and len(request) < 4 + length:
            return b"", 0
        used = 4 + length if write else 4
        self.requests += 1
        if self._overruns > 0:
            self._overruns -= 1
            return bytes([0xEE, 0x07]), used
        if register + length > len(self.registers) or length == 0:
            return bytes([0xEE, 0x04]), used
        if write:
            data = request[4 : 4 + length]
            if register == REGISTERS["OFFSETS"] and self.registers[REGISTERS["OPR_MODE"]] != MODES["CONFIG"]:
                return bytes([0xEE, 0x03]), used  # offsets are writable in CONFIG mode only
            self.registers[register : register + length] = data
            if register == REGISTERS["OPR_MODE"]:
                time.sleep(0.019 if data[0] == MODES["CONFIG"] else 0.007)
            return bytes([0xEE, 0x01]), used
        self._refresh()
        return bytes([0xBB, length]) + bytes(self.registers[register : register + length]), used

    def text_line(self) -> bytes:
        q = self.quaternion()
        s, g, a, m = self.calibration()
        if self.text_format == "quaternion":
            return f"Quaternion: {q[0]:.4f}, {q[1]:.4f}, {q[2]:.4f}, {q[3]:.4f}\r\n".encode()
        heading, roll, pitch = quat_to_heading_roll_pitch(q)
        if self.text_format == "orientation":
            return f"Orientation: {heading:.2f} {roll:.2f} {pitch:.2f}\r\nCalibration: {s} {g} {a} {m}\r\n".encode()
        return f"X: {heading:.4f}\tY: {roll:.4f}\tZ: {pitch:.4f}\t\tSys:{s} G:{g} A:{a} M:{m}\r\n".encode()

    # ---- the line ----
    def _write(self, data: bytes) -> None:
        time.sleep(len(data) * 10 / self.baud)  # 8N1: ten bit times a byte
        if time.monotonic() < self._garble_until:
            noise = self._rng.integers(0, 256, len(data), dtype=np.uint8).tobytes().replace(b"\n", b"?")
            data = noise[:-1] + b"\n" if data.endswith(b"\n") else noise  # lines stay lines, their content is noise
        self._line.write(data)

    def _run(self) -> None:
        pending = b""
        next_line = time.monotonic()
        while not self._stop.is_set():
            if not self._line.plugged:
                pending = b""
            incoming = self._line.read(0.005)
            if time.monotonic() < self._stall_until:
                continue  # a stalled chip drops what it hears
            if self.protocol == "text":
                if time.monotonic() >= next_line:
                    self._write(self.text_line())
                    next_line = max(next_line + 1.0 / self.text_rate, time.monotonic() - 0.1)
                continue
            pending += incoming
            while pending:
                reply, used = self.answer(pending)
                if used == 0:
                    break
                pending = pending[used:]
                self._write(reply)
