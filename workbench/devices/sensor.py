"""The live sensor: a reader thread on a serial port, and the driver that lets it steer a joint.

`Sensor` opens the port (pyserial), detects the protocol (the BNO055's UART registers, or a sketch's
text lines) and polls at up to ``rate`` Hz on its own thread. It keeps the latest `Reading` and a
``status``: ``connecting``, ``connected``, ``no data`` (the port is open but silent), ``bad data``
(bytes that are not the protocol: garbage, a wrong baud rate), ``disconnected`` (the port went away;
it reconnects by itself). Nothing it meets on the line raises into the caller or blocks the kernel.

`SensorDriver` maps each reading onto the instrument's filter grid (`SensorMapping`) and sets the
target of the controlled joint's position control; when the sensor is lost it keeps the last target
(``on_loss="hold"``) or lets the joint go (``"release"``).
"""

from __future__ import annotations

import threading
import time

from ..core.engine.background import Background, DeviceStatus
from ..core.errors import NotABno055Error, SensorError
from ..core.instrument.sensor_mapping import Aim, SensorMapping
from ..core.problems import Callbacks, Problems
from .bno055 import Bno055Uart, Reading, parse_text_line

__all__ = ["Sensor", "SensorDriver", "list_ports"]


def _serial():
    try:
        import serial
    except ImportError:
        raise SensorError("the sensor needs the [sensor] extra: pip install 'puppeteering-workbench[sensor]'") from None
    return serial


def list_ports() -> list[str]:
    """Serial ports on this computer (pyserial's list_ports)."""
    _serial()
    from serial.tools import list_ports as lp

    return [p.device for p in lp.comports()]


class Sensor(Background):
    """Reads a BNO055 (or a sketch printing its orientation) on ``port`` in the background.

    ``protocol``: ``"uart"``, ``"text"`` or ``"auto"`` (UART tried first, then text lines).
    ``silence``: seconds without a reading before the status says ``no data``. A listener that fails is
    reported to ``problems`` (the engine's, where a page shows them) and the readings go on.
    """

    thread_name = "workbench-sensor"

    def __init__(
        self,
        port: str,
        protocol: str = "auto",
        baud: int = 115200,
        rate: float = 100.0,
        silence: float = 0.5,
        offsets: str | None = None,
        problems: Problems | None = None,
    ):
        if protocol not in ("auto", "uart", "text"):
            raise SensorError(f"protocol must be uart, text or auto, got {protocol!r}")
        self.port, self.protocol, self.baud, self.rate, self.silence, self.offsets = port, protocol, baud, rate, silence, offsets
        self.latest: Reading | None = None
        self.status = DeviceStatus.STOPPED
        self.detail = ""  # the last problem, in words
        self.chip_id: int | None = None
        self.active_protocol: str | None = None
        self.readings = self.retried = self.reconnects = self.bad = 0
        self._listeners = Callbacks(problems or Problems())
        super().__init__()
        self._last_good = 0.0

    def add_listener(self, callback) -> None:
        """Call ``callback(reading)`` on the sensor's thread for every reading."""
        self._listeners.add(callback)

    def remove_listener(self, callback) -> None:
        self._listeners.remove(callback)

    def _starting(self) -> None:
        _serial()

    def _stopped(self) -> None:
        self.status = DeviceStatus.STOPPED

    @property
    def fresh(self) -> bool:
        """Whether the latest reading is recent (younger than ``silence``)."""
        return self.latest is not None and time.monotonic() - self.latest.time < self.silence

    def _set(self, status: "DeviceStatus", detail: str = "") -> None:
        self.status, self.detail = status, detail

    def _publish(self, reading: Reading) -> None:
        self.latest = reading
        self.readings += 1
        self._last_good = reading.time
        self._set(DeviceStatus.CONNECTED)
        self._listeners(reading)  # a broken listener is reported, and the sensor goes on

    # ---- the thread ----
    def _run(self) -> None:
        serial = _serial()
        self._set(DeviceStatus.CONNECTING)
        lost = False  # a connection that gave readings has gone: the next open is a reconnect
        while not self._stop.is_set():
            readings = self.readings
            try:
                with serial.Serial(self.port, self.baud, timeout=0.05, write_timeout=0.5) as line:
                    if lost:
                        self.reconnects += 1
                        lost = False
                    self._last_good = time.monotonic()
                    self._serve(line)
            except Exception as exc:  # SerialException, OSError, termios.error (a pty that vanished): never the end
                self._set(DeviceStatus.DISCONNECTED, str(exc) or type(exc).__name__)
            lost = lost or self.readings > readings
            if not self._stop.is_set():
                self._stop.wait(0.25)  # then try again (a start-up that found no chip, or a device that may come back)

    def _serve(self, line) -> None:
        """Read from an open port until it fails (raises) or the sensor is stopped."""
        protocol = self.protocol
        if protocol in ("auto", "uart"):
            chip = Bno055Uart(line)
            try:
                self.chip_id = chip.begin()
                if self.offsets:
                    chip.load_offsets(self.offsets)
                self.active_protocol = "uart"
                self._poll_uart(chip)
                return
            except SensorError as exc:
                self.retried += chip.retried
                if protocol == "uart":
                    self._set(DeviceStatus.BAD_DATA if isinstance(exc, NotABno055Error) else DeviceStatus.NO_DATA, str(exc))
                    self._stop.wait(0.25)
                    return
        self.active_protocol = "text"
        self._read_text(line)

    def _poll_uart(self, chip: Bno055Uart) -> None:
        period, failures, next_poll = 1.0 / self.rate, 0, time.monotonic()
        while not self._stop.is_set():
            try:
                reading = chip.poll()
                failures = 0
                self._publish(reading)
            except SensorError as exc:
                failures += 1
                self._set(DeviceStatus.BAD_DATA if isinstance(exc, NotABno055Error) else DeviceStatus.NO_DATA, str(exc))
                if failures >= 5:  # the chip may have been reset or replugged: start it up again
                    self.retried += chip.retried
                    chip.retried = 0
                    try:
                        chip.begin()
                        failures = 0
                    except SensorError as again:
                        self._set(self.status, str(again))
            self.retried += chip.retried
            chip.retried = 0
            next_poll = max(next_poll + period, time.monotonic())
            self._stop.wait(max(0.0, next_poll - time.monotonic()))

    def _read_text(self, line) -> None:
        buffer = b""
        while not self._stop.is_set():
            chunk = line.read(256)
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            buffer = buffer[-512:]  # a line never ends: keep the tail, not all of it
            calibration = self.latest.calibration if self.latest is not None else None
            for raw in lines:
                quat, cal = parse_text_line(raw.decode("ascii", errors="replace"))
                calibration = cal or calibration
                if quat is not None:
                    self._publish(Reading(time.monotonic(), quat, calibration))
                elif raw.strip() and cal is None:
                    self.bad += 1
                    if time.monotonic() - self._last_good > self.silence:
                        self._set(DeviceStatus.BAD_DATA, f"not an orientation line: {raw[:40]!r}")
            if not chunk and time.monotonic() - self._last_good > self.silence:
                self._set(DeviceStatus.NO_DATA, f"nothing from {self.port} for {time.monotonic() - self._last_good:.1f} s")


class SensorDriver:
    """The sensor steers ``joint`` (position control) onto the instrument's grid.

    Every reading is mapped (`SensorMapping`: azimuth → angle, elevation → height, the nearest filter)
    and becomes the joint's target; ``png`` and ``sca`` start its reach (the engine's reach, the grip; png
    None: its default), and what is set later (a panel, OSC) stays. ``on_loss``: when readings stop for
    ``sensor.silence`` seconds, ``"hold"`` keeps the last target, ``"release"`` lets the joint go.
    """

    def __init__(
        self,
        sensor: Sensor,
        engine,
        joint: str = "right_hand",
        mapping: SensorMapping | None = None,
        png: int | None = None,
        sca: float = 1.0,
        on_loss: str = "hold",
    ):
        if on_loss not in ("hold", "release"):
            raise SensorError(f"on_loss must be 'hold' or 'release', got {on_loss!r}")
        self.sensor, self.engine, self.joint = sensor, engine, joint
        self.mapping = mapping or SensorMapping()
        self.png, self.sca, self.on_loss = png, sca, on_loss
        self.aim: Aim | None = None
        self.active = False
        self._watchdog: threading.Thread | None = None
        self._lock = threading.Lock()  # a reading in flight on the sensor's thread finishes before `stop` lets go

    def start(self) -> "SensorDriver":
        self.engine.index_for(self.joint)  # build (or load) the KD-tree now, not on the sensor's thread
        self.active = True
        self.sensor.add_listener(self.on_reading)
        if self.on_loss == "release":
            self._watchdog = threading.Thread(target=self._watch, name="workbench-sensor-watchdog", daemon=True)
            self._watchdog.start()
        return self

    def stop(self) -> None:
        """The sensor no longer drives the target; the joint is let go."""
        with self._lock:
            self.active = False
            self.sensor.remove_listener(self.on_reading)
        self.engine.clear_reach(self.joint)

    def set_zero(self) -> None:
        """Take the sensor's current orientation as facing forward, level."""
        if self.sensor.latest is not None:
            self.mapping.set_zero(self.sensor.latest.quat)

    def on_reading(self, reading: Reading) -> None:
        with self._lock:
            if self.active:
                self._drive(reading)

    def _drive(self, reading: Reading) -> None:
        try:
            self.aim = self.mapping.aim(reading.quat)
            new = all(r.name != self.joint for r in self.engine.controls.reaches)  # else keep what a person set
            self.engine.set_reach(self.joint, self.aim.target, png=self.png if new else None, sca=self.sca if new else None)
        except Exception as exc:  # keep the sensor thread alive whatever the engine says; the page says it
            self.engine.problems.report("the sensor's steering", exc)

    def _watch(self) -> None:
        released = False
        while self.active:
            lost = not self.sensor.fresh
            if lost and not released:
                self.engine.clear_reach(self.joint)
            released = lost
            time.sleep(0.05)
