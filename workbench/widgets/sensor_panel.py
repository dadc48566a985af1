"""The live sensor in the workbench: choose a port, connect, watch its status, let it drive a joint."""

from __future__ import annotations

import errno
import html
import sys

import ipywidgets as widgets

from ..core.engine.background import DeviceStatus
from ..core.errors import SensorError
from ..core.instrument.sensor_mapping import SensorMapping
from .common import KernelThread, Line, Status

__all__ = ["SensorPanel"]

SIMULATOR = "simulator (no hardware)"
#: the four calibration levels the BNO055 reports, in its order, with what each one is
LEVELS = (
    ("system", "How well the sensor's fusion of its three sensors is calibrated overall, from 0 (not yet) to 3 (fully)."),
    ("gyroscope", "The gyroscope's calibration, 0 to 3: keep the sensor still for a few seconds to raise it."),
    ("accelerometer", "The accelerometer's calibration, 0 to 3: hold the sensor in a few different positions to raise it."),
    ("magnetometer", "The magnetometer's calibration, 0 to 3: move the sensor in a slow figure of eight to raise it."),
)
PROTOCOLS = {"uart": "BNO055 registers", "text": "text lines"}
MISSING_PYSERIAL = (
    "The live sensor needs pyserial, which is not installed here. Install it with "
    '<code>pip install pyserial</code> (or <code>pip install -e ".[app]"</code> in the workbench\'s folder) '
    "and restart the kernel."
)
#: why a port cannot be opened, in words a user can act on
OPEN_ERRORS = {
    errno.ENOENT: "there is no such port: check its name, and that the sensor is plugged in",
    errno.EACCES: (
        "permission denied: add yourself to the dialout group and log in again"
        if sys.platform == "linux"
        else "permission denied: close any other program that has it open (a serial monitor, say)"
    ),
    errno.EBUSY: "another program is using it",
}
#: what a port is called on this system, for the port box's hint
PORT_EXAMPLE = {"win32": "e.g. COM3", "darwin": "e.g. /dev/cu.usbserial-0001"}.get(sys.platform, "e.g. /dev/ttyUSB0")


WIDE = {"description_width": "110px"}  # the panel's labels, one width


class SensorPanel(widgets.VBox):
    """Port list (pyserial's, plus a simulated BNO055), protocol, connect/disconnect, the status with the
    four calibration levels and where the sensor points, "sensor drives the target", set zero.

    What can be pressed always follows the sensor's state: "sensor drives" and "set zero" wait for a
    connection, a lost connection offers to stop retrying, and nothing stale is shown once the sensor is
    gone. The status refreshes four times a second on the kernel's event loop (`KernelThread`): only the
    kernel's thread touches widgets, never the sensor's.
    """

    def __init__(self, engine, joint: str = "right_hand", mapping: SensorMapping | None = None, **kwargs):
        from ..devices import bno055_sim
        from ..devices.sensor import list_ports

        self.engine, self.joint, self.mapping = engine, joint, mapping or SensorMapping()
        self.sensor = self.driver = self.simulator = None
        self.kernel = KernelThread()
        self._repeat = None
        try:
            ports, self.pyserial = list_ports(), True
        except SensorError:  # pyserial is missing: say so, and offer nothing that needs it
            ports, self.pyserial = [], False
        simulator = self._port_widgets(ports)
        limb = joint.replace("_", " ")
        self.drives = widgets.Checkbox(
            value=False,
            description=f"sensor drives the {limb} target",
            indent=False,
            disabled=True,
            tooltip=f"While ticked, where the sensor points becomes the target the {limb} reaches for.",
        )
        self.zero = widgets.Button(
            description="set zero", disabled=True, tooltip="Take the way the sensor points now as straight ahead and level."
        )
        self.discrete = widgets.Checkbox(
            value=self.mapping.discrete,
            description="snap to the nearest filter",
            indent=False,
            tooltip="Aim at the instrument's nearest filter rather than anywhere on its cylinder.",
        )
        idle = "not connected" if simulator else f"not connected · {html.escape(bno055_sim.NOT_AVAILABLE)}"
        self.state = Status(
            idle if self.pyserial else MISSING_PYSERIAL, description="status", style=WIDE, tooltip="What the sensor is doing now."
        )
        self.port.observe(self._on_port, "value")
        self.calibration = [
            widgets.IntProgress(
                value=0, min=0, max=3, description=name, tooltip=tip, style=WIDE, layout=widgets.Layout(width="300px")
            )
            for name, tip in LEVELS
        ]
        self.orientation = widgets.HTML(
            "",
            description="pointing at",
            style=WIDE,
            tooltip="Where the sensor points, and the instrument's filter nearest that direction: "
            "the target when the sensor drives.",
        )
        self.status = Status()
        port_label = widgets.Label("port", layout=widgets.Layout(width="110px", justify_content="flex-end", padding="0 8px 0 0"))
        super().__init__(
            [
                widgets.HBox([port_label, self.port]),
                self.protocol,
                widgets.HBox([self.connect, self.zero]),
                self.drives,
                self.discrete,
                self.state,
                Line("calibration (0 to 3):"),
                *self.calibration,
                self.orientation,
                self.status,
            ],
            **kwargs,
        )
        self.connect.observe(self._on_connect, "value")
        self.drives.observe(self._on_drives, "value")
        self.discrete.observe(lambda change: setattr(self.mapping, "discrete", change["new"]), "value")
        self.zero.on_click(lambda button: self.driver and self.driver.set_zero())

    def _port_widgets(self, ports: list[str]) -> list[str]:
        """The port (the simulator first where there is one), the protocol and connect; the simulator's name, or none."""
        from ..devices import bno055_sim

        simulator = [SIMULATOR] if bno055_sim.AVAILABLE else []
        port_tip = "The serial port the sensor is plugged into" + (
            ", or the simulator to try it all without hardware." if simulator else f" ({bno055_sim.NOT_AVAILABLE})."
        )
        # no description: the page shows a text box's tooltip only when it has none, so the label is its own
        self.port = widgets.Combobox(
            options=[*simulator, *ports],
            value=(simulator or ports or [""])[0],
            ensure_option=False,
            tooltip=port_tip,
            placeholder=PORT_EXAMPLE,
            layout=widgets.Layout(flex="1 1 auto"),
        )
        self.protocol = widgets.ToggleButtons(
            options=[("find out", "auto"), ("registers (uart)", "uart"), ("text lines", "text")],
            value="auto",
            description="protocol",
            style=WIDE,
            tooltip="How the sensor talks: uart is the BNO055's own register protocol over a serial adapter, text is the "
            "lines an Arduino sketch prints.",
            tooltips=[
                "Try the BNO055's registers first, then text lines.",
                "A BNO055 wired to a USB serial adapter, read through its UART registers.",
                "An Arduino running one of Adafruit's BNO055 example sketches, which prints text lines.",
            ],
        )
        self.connect = widgets.ToggleButton(
            value=False,
            description="connect",
            icon="plug",
            disabled=not self.pyserial,
            tooltip="Open the port and start reading the sensor; press again to let it go.",
        )
        return simulator

    @property
    def _port_name(self) -> str:
        return "the simulator" if self.simulator is not None else self.port.value

    def _on_port(self, change) -> None:
        """Another port chosen: a refusal to connect to the last one is past."""
        if self.state.problem and not self.connect.value:
            self.state.clear("not connected")

    def _on_connect(self, change) -> None:
        if change["new"]:
            try:
                self._open()
            except SensorError as exc:
                self.connect.value = False  # closes what was opened, and the button offers to connect again
                self.state.failed(f"not connected — {exc}")
                return
            self.state.clear()
            self._repeat = self.kernel.every(0.25, self.refresh)
        else:
            self._close()
            self.state.clear("not connected")
        self.refresh()

    def _open(self) -> None:
        from ..devices.bno055_sim import Bno055Simulator
        from ..devices.sensor import Sensor, SensorDriver

        port = self.port.value.strip()
        if not port:
            raise SensorError("choose a port first (or the simulator)")
        if port == SIMULATOR:
            self.simulator = Bno055Simulator(protocol="text" if self.protocol.value == "text" else "uart").start()
            port = self.simulator.port
        _check_port(port)
        self.sensor = Sensor(port, protocol=self.protocol.value, problems=self.engine.problems).start()
        self.driver = SensorDriver(self.sensor, self.engine, self.joint, self.mapping)
        if self.drives.value:
            self.driver.start()

    def _close(self) -> None:
        if self._repeat is not None:
            self._repeat.cancel()
        if self.driver is not None and self.driver.active:
            self.driver.stop()
        for part in (self.sensor, self.simulator):
            if part is not None:
                part.stop()
        self.sensor = self.driver = self.simulator = self._repeat = None
        self.drives.value = False

    def _on_drives(self, change) -> None:
        if self.driver is None:
            return
        if change["new"]:
            self.status.run(self.driver.start)
        else:
            self.driver.stop()

    def refresh(self) -> None:
        """Show the sensor's state now: the button, what can be pressed, the status line, bars and heading."""
        sensor = self.sensor
        status = sensor.status if sensor is not None else None
        connected, lost = status == DeviceStatus.CONNECTED, status == DeviceStatus.DISCONNECTED
        self.connect.description, self.connect.icon = (
            ("connect", "plug") if sensor is None else ("stop retrying", "stop") if lost else ("disconnect", "unlink")
        )
        self.zero.disabled = not connected
        self.drives.disabled = not connected and not self.drives.value  # it can always be switched off
        reading = sensor.latest if connected else None
        for bar, level in zip(self.calibration, (reading and reading.calibration) or (0, 0, 0, 0)):
            bar.value = level
        self.orientation.value = self._heading(reading) if reading is not None else ""
        if sensor is not None:
            self.state.value = self._words(sensor)

    def _words(self, sensor) -> str:
        """The sensor's status in plain words, naming the port, with its own detail in small print."""
        port, status = html.escape(self._port_name), sensor.status
        detail = f" <small>({html.escape(sensor.detail)})</small>" if sensor.detail else ""
        if status == DeviceStatus.CONNECTED:
            n = sensor.reconnects
            counts = f" · reconnected {n} time{'s' if n > 1 else ''}" if n else ""
            return (
                f"<b style='color:#1b7f2a'>connected</b> to {port} ({PROTOCOLS.get(sensor.active_protocol, '')}) · "
                f"{sensor.readings} readings{counts}"
            )
        if status == DeviceStatus.NO_DATA:
            return f"<b style='color:#b36b00'>no data</b>: {port} is open but the sensor says nothing — check its wiring{detail}"
        if status == DeviceStatus.BAD_DATA:
            return (
                f"<b style='color:#b00020'>bad data</b>: what comes from {port} is not the sensor's — "
                f"check the protocol and the baud rate{detail}"
            )
        if status == DeviceStatus.DISCONNECTED:
            if sensor.readings:  # it worked and went away: unplugged, which its detail only repeats
                return f"<b style='color:#b00020'>connection lost</b> on {port} — trying again (press “stop retrying” to give up)"
            return f"<b style='color:#b00020'>cannot reach the sensor</b> on {port} — trying again{detail}"
        return f"connecting to {port}…"

    def _heading(self, reading) -> str:
        h, r, p = reading.heading_roll_pitch
        aim = (
            self.driver.aim
            if self.driver is not None and self.driver.active and self.driver.aim
            else self.mapping.aim(reading.quat)
        )
        up = f"{abs(aim.elevation):.0f}° {'up' if aim.elevation >= 0 else 'down'}"
        return (
            f"heading {h:.0f}°, roll {r:.0f}°, pitch {p:.0f}° → {aim.azimuth:.0f}° round from straight ahead, {up}: "
            f"filter {aim.filter}, ring {aim.ring + 1} of {self.mapping.bank.rings} from the floor"
        )

    def close(self):
        self._close()
        super().close()


def _check_port(port: str) -> None:
    """Open and close ``port`` once, so that a wrong name is said now (the reader would retry it for ever)."""
    import serial

    try:
        serial.Serial(port).close()
    except (serial.SerialException, OSError) as exc:
        raise SensorError(f"cannot open {port}: {OPEN_ERRORS.get(exc.errno, str(exc))}") from None
