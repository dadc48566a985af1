"""The Bosch BNO055 orientation sensor's two wire formats (extra ``[sensor]``: pyserial).

**UART register protocol** (datasheet rev 1.4 §4.7): a read is ``AA 01 reg len``, answered ``BB len
data…``; a write is ``AA 00 reg len data…``, answered ``EE 01``; errors come back as ``EE status``.
``EE 07`` (bus over-run) is frequent while the chip fuses: the input is flushed and the request sent
again. Start-up checks CHIP_ID, selects register page 0 and switches to NDOF fusion (the mode switch
needs 19 ms into CONFIG and 7 ms out of it). Each poll reads the quaternion (0x20, four int16 LE,
1.0 = 2^14) and CALIB_STAT (0x35: two bits each for system, gyroscope, accelerometer, magnetometer).

**Text lines**, as the Adafruit_BNO055 example sketches print them on a microcontroller's USB serial:
``X: h Y: r Z: p`` (optionally ``Sys:s G:g A:a M:m``), ``Orientation: h r p``, ``Calibration: s g a m``
and ``Quaternion: w, x, y, z``; heading, roll and pitch in degrees.

Euler angles here follow the chip's order: heading about the sensor's Z (up) axis, clockwise like a
compass; then pitch about X; then roll about Y — q = Rz(−heading)·Rx(pitch)·Ry(roll).
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import BusError, NotABno055Error, SensorError
from ..core.quat import quat_from_euler, quat_to_euler

__all__ = [
    "Bno055Uart",
    "BusError",
    "NotABno055Error",
    "Reading",
    "SensorError",
    "euler_to_quat",
    "quat_to_heading_roll_pitch",
    "parse_text_line",
    "CHIP_ID",
    "REGISTERS",
    "STATUS",
]

CHIP_ID = 0xA0
REGISTERS = {
    "CHIP_ID": 0x00,
    "PAGE_ID": 0x07,
    "QUA_DATA": 0x20,
    "CALIB_STAT": 0x35,
    "OPR_MODE": 0x3D,
    "SYS_TRIGGER": 0x3F,
    "OFFSETS": 0x55,
}
MODES = {"CONFIG": 0x00, "NDOF": 0x0C}
OFFSETS_LENGTH = 22  # 0x55 … 0x6A: accelerometer, magnetometer and gyroscope offsets, radii
QUAT_SCALE = 1 << 14
STATUS = {
    0x01: "write success",
    0x02: "read fail",
    0x03: "write fail",
    0x04: "invalid register address",
    0x05: "register write disabled",
    0x06: "wrong start byte",
    0x07: "bus over-run",
    0x08: "length too long",
    0x09: "length too short",
    0x0A: "receive character timeout",
}


def _bus_error(status: int, request: str) -> BusError:
    return BusError(status, f"BNO055 answered {request} with EE {status:02X} ({STATUS.get(status, 'unknown status')})")


@dataclass(frozen=True)
class Reading:
    """One orientation: ``quat`` (w, x, y, z) in the sensor's frame, ``time`` (time.monotonic()),
    ``calibration`` (system, gyroscope, accelerometer, magnetometer; 0–3 each) where the source says."""

    time: float
    quat: np.ndarray
    calibration: tuple[int, int, int, int] | None = None

    @property
    def heading_roll_pitch(self) -> tuple[float, float, float]:
        return quat_to_heading_roll_pitch(self.quat)


def euler_to_quat(heading: float, roll: float, pitch: float) -> np.ndarray:
    """The chip's Euler angles (degrees) as a unit quaternion (w, x, y, z)."""
    return quat_from_euler((-heading, pitch, roll), "ZXY")


def quat_to_heading_roll_pitch(q) -> tuple[float, float, float]:
    """Inverse of `euler_to_quat`; heading in [0, 360)."""
    z, x, y = quat_to_euler(np.asarray(q, dtype=np.float64), "ZXY")
    return (float(-z % 360.0), float(y), float(x))


def _unpack_calibration(byte: int) -> tuple[int, int, int, int]:
    return ((byte >> 6) & 3, (byte >> 4) & 3, (byte >> 2) & 3, byte & 3)


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_TEXT_FORMS = {
    "xyz": re.compile(rf"X:\s*({_NUMBER})\s+Y:\s*({_NUMBER})\s+Z:\s*({_NUMBER})"),
    "orientation": re.compile(rf"Orientation:\s*({_NUMBER})[\s,]+({_NUMBER})[\s,]+({_NUMBER})"),
    "quaternion": re.compile(rf"Quaternion:\s*({_NUMBER})[\s,]+({_NUMBER})[\s,]+({_NUMBER})[\s,]+({_NUMBER})"),
}
_CALIBRATION = [
    re.compile(r"Sys:\s*(\d)\s+G:\s*(\d)\s+A:\s*(\d)\s+M:\s*(\d)"),
    re.compile(r"Calibration:\s*(\d)[\s,]+(\d)[\s,]+(\d)[\s,]+(\d)"),
]


def parse_text_line(line: str) -> tuple[np.ndarray | None, tuple[int, int, int, int] | None]:
    """``(quat or None, calibration or None)`` from one line of an Adafruit-style sketch.

    A line with neither (a banner, a half-received line, noise) gives ``(None, None)``; a quaternion
    that is not finite or has no length counts as none."""
    quat = None
    m = _TEXT_FORMS["quaternion"].search(line)
    if m:
        quat = np.array([float(v) for v in m.groups()])
    else:
        for form in ("xyz", "orientation"):
            m = _TEXT_FORMS[form].search(line)
            if m:
                heading, roll, pitch = (float(v) for v in m.groups())
                quat = euler_to_quat(heading, roll, pitch) if np.isfinite([heading, roll, pitch]).all() else None
                break
    if quat is not None:
        norm = np.linalg.norm(quat)
        quat = quat / norm if np.isfinite(norm) and norm > 1e-6 else None
    calibration = None
    for pattern in _CALIBRATION:
        m = pattern.search(line)
        if m:
            calibration = tuple(min(int(v), 3) for v in m.groups())
            break
    return quat, calibration


class Bno055Uart:
    """The register protocol over an open pyserial port (anything with ``write``, ``read`` and
    ``reset_input_buffer``). ``retried`` counts the EE 07 over-runs that were retried."""

    def __init__(self, port, retries: int = 5):
        self.port, self.retries = port, retries
        self.retried = 0
        self.chip_id: int | None = None

    def _exchange(self, frame: bytes, request: str) -> bytes:
        """Send one request; return a read's data (b"" for a write); retry over-runs after a flush."""
        for attempt in range(self.retries + 1):
            self.port.reset_input_buffer()
            self.port.write(frame)
            head = self.port.read(2)
            if len(head) < 2:
                raise SensorError(f"no answer from the BNO055 to {request} (is it wired for UART, at this baud rate?)")
            if head[0] == 0xBB:
                data = self.port.read(head[1])
                if len(data) < head[1]:
                    raise SensorError(f"the BNO055's answer to {request} stopped after {len(data)} of {head[1]} bytes")
                return data
            if head[0] == 0xEE:
                if head[1] == 0x01 and frame[1] == 0x00:
                    return b""
                if head[1] == 0x07 and attempt < self.retries:
                    self.retried += 1
                    continue
                raise _bus_error(head[1], request)
            raise NotABno055Error(f"not a BNO055 answer to {request}: starts with {head.hex(' ')} (wrong baud rate or protocol?)")
        raise _bus_error(0x07, request)

    def read(self, register: int, length: int) -> bytes:
        data = self._exchange(bytes([0xAA, 0x01, register, length]), f"read 0x{register:02X}")
        if len(data) != length:
            raise SensorError(f"the BNO055 answered read 0x{register:02X} with {len(data)} bytes, not {length}")
        return data

    def write(self, register: int, data: bytes) -> None:
        self._exchange(bytes([0xAA, 0x00, register, len(data)]) + bytes(data), f"write 0x{register:02X}")

    def set_mode(self, mode: str) -> None:
        self.write(REGISTERS["OPR_MODE"], bytes([MODES[mode]]))
        time.sleep(0.019 if mode == "CONFIG" else 0.007)

    def begin(self) -> int:
        """Check the chip, select page 0, start NDOF fusion; return the chip id."""
        chip = self.read(REGISTERS["CHIP_ID"], 1)[0]
        if chip != CHIP_ID:
            raise NotABno055Error(f"CHIP_ID is 0x{chip:02X}, not a BNO055's 0x{CHIP_ID:02X}")
        self.write(REGISTERS["PAGE_ID"], b"\x00")
        self.set_mode("CONFIG")
        self.set_mode("NDOF")
        self.chip_id = chip
        return chip

    def poll(self) -> Reading:
        """The quaternion and the calibration levels, now."""
        raw = np.frombuffer(self.read(REGISTERS["QUA_DATA"], 8), dtype="<i2").astype(np.float64) / QUAT_SCALE
        calibration = _unpack_calibration(self.read(REGISTERS["CALIB_STAT"], 1)[0])
        norm = np.linalg.norm(raw)
        if not norm > 0.5:  # all zeros: still in CONFIG mode, or not fused yet
            raise SensorError(f"the BNO055 gave no orientation yet (quaternion {raw.round(3).tolist()})")
        return Reading(time.monotonic(), raw / norm, calibration)

    def read_offsets(self) -> bytes:
        """The calibration offsets (22 bytes from 0x55), read in CONFIG mode."""
        self.set_mode("CONFIG")
        try:
            return self.read(REGISTERS["OFFSETS"], OFFSETS_LENGTH)
        finally:
            self.set_mode("NDOF")

    def write_offsets(self, offsets: bytes) -> None:
        if len(offsets) != OFFSETS_LENGTH:
            raise SensorError(f"calibration offsets are {OFFSETS_LENGTH} bytes, got {len(offsets)}")
        self.set_mode("CONFIG")
        try:
            self.write(REGISTERS["OFFSETS"], offsets)
        finally:
            self.set_mode("NDOF")

    def save_offsets(self, path) -> None:
        """Save the calibration (so that a show does not start with figure-of-eight waving)."""
        Path(path).write_text(json.dumps({"bno055_offsets": self.read_offsets().hex()}) + "\n")

    def load_offsets(self, path) -> None:
        try:
            offsets = bytes.fromhex(json.loads(Path(path).read_text())["bno055_offsets"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SensorError(f"{path}: not a BNO055 calibration file ({exc})") from None
        self.write_offsets(offsets)
