"""The live sensor in the workbench: choose a port, connect, watch its status, let it drive a joint."""

from __future__ import annotations

import threading

import ipywidgets as widgets

from ..core.errors import WorkbenchError
from ..core.sensor_mapping import SensorMapping
from .common import Status

__all__ = ["SensorPanel"]

SIMULATOR = "simulator (no hardware)"
LEVELS = ("sys", "gyr", "acc", "mag")


class SensorPanel(widgets.VBox):
    """Port list (pyserial's, plus a simulated BNO055), protocol, connect/disconnect, the status with the
    four calibration levels and the current orientation, "sensor drives target", set zero.

    The status refreshes a few times a second on a timer thread; the sensor's own thread never touches
    the widgets.
    """

    def __init__(self, engine, joint: str = "right_hand", mapping: SensorMapping | None = None, **kwargs):
        from ..devices.sensor import list_ports  # the [sensor] extra, asked for when the panel is made

        self.engine, self.joint, self.mapping = engine, joint, mapping or SensorMapping()
        self.sensor = self.driver = self.simulator = None
        try:
            ports = list_ports()
        except WorkbenchError:
            ports = []
        self.port = widgets.Combobox(options=[SIMULATOR, *ports], value=SIMULATOR, description="port", ensure_option=False)
        self.protocol = widgets.ToggleButtons(options=["auto", "uart", "text"], value="auto", description="protocol")
        self.connect = widgets.ToggleButton(value=False, description="connect", icon="plug")
        self.drives = widgets.Checkbox(value=False, description=f"sensor drives the {joint} target", indent=False)
        self.zero = widgets.Button(description="set zero", tooltip="take the sensor's current orientation as facing forward")
        self.discrete = widgets.Checkbox(value=self.mapping.discrete, description="snap to the nearest filter", indent=False)
        self.state = widgets.HTML("not connected")
        self.calibration = [widgets.IntProgress(value=0, min=0, max=3, description=name,
                                                layout=widgets.Layout(width="220px")) for name in LEVELS]
        self.orientation = widgets.HTML("")
        self.status = Status()
        super().__init__([self.port, self.protocol, widgets.HBox([self.connect, self.zero]), self.drives, self.discrete,
                          self.state, *self.calibration, self.orientation, self.status], **kwargs)
        self.connect.observe(self._on_connect, "value")
        self.drives.observe(self._on_drives, "value")
        self.discrete.observe(lambda change: setattr(self.mapping, "discrete", change["new"]), "value")
        self.zero.on_click(lambda button: self.driver and self.driver.set_zero())
        self._timer: threading.Timer | None = None

    def _on_connect(self, change) -> None:
        if change["new"]:
            self.status.run(self._open)
            if self.sensor is None:
                self.connect.value = False
                return
            self.connect.description, self.connect.icon = "disconnect", "unlink"
            self._tick()
        else:
            self._close()
            self.connect.description, self.connect.icon = "connect", "plug"
            self.state.value = "not connected"

    def _open(self) -> None:
        from ..devices.bno055_sim import Bno055Simulator
        from ..devices.sensor import Sensor, SensorDriver

        port = self.port.value
        if port == SIMULATOR:
            self.simulator = Bno055Simulator(protocol="text" if self.protocol.value == "text" else "uart").start()
            port = self.simulator.port
        self.sensor = Sensor(port, protocol=self.protocol.value).start()
        self.driver = SensorDriver(self.sensor, self.engine, self.joint, self.mapping)
        if self.drives.value:
            self.driver.start()

    def _close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        if self.driver is not None and self.driver.active:
            self.driver.stop()
        for part in (self.sensor, self.simulator):
            if part is not None:
                part.stop()
        self.sensor = self.driver = self.simulator = None

    def _on_drives(self, change) -> None:
        if self.driver is None:
            return
        if change["new"]:
            self.status.run(self.driver.start)
        else:
            self.driver.stop()

    def refresh(self) -> None:
        """Show the sensor's status, calibration and orientation now."""
        sensor = self.sensor
        if sensor is None:
            return
        colour = {"connected": "#1b7f2a", "no data": "#b36b00", "bad data": "#b00020", "disconnected": "#b00020"}.get(sensor.status, "#555")
        detail = f" — {sensor.detail}" if sensor.detail and sensor.status != "connected" else ""
        self.state.value = (f"<b style='color:{colour}'>{sensor.status}</b> {sensor.active_protocol or ''} · "
                            f"{sensor.readings} readings · {sensor.retried} retried · {sensor.reconnects} reconnects{detail}")
        reading = sensor.latest
        if reading is not None:
            for bar, level in zip(self.calibration, reading.calibration or (0, 0, 0, 0)):
                bar.value = level
            h, r, p = reading.heading_roll_pitch
            aim = self.driver.aim if self.driver is not None and self.driver.active else self.mapping.aim(reading.quat)
            self.orientation.value = (f"heading {h:.0f}° roll {r:.0f}° pitch {p:.0f}° → azimuth {aim.azimuth:.0f}°, "
                                      f"elevation {aim.elevation:.0f}°, filter {aim.filter} (ring {aim.ring})")

    def _tick(self) -> None:
        self.refresh()
        if self.sensor is not None:
            self._timer = threading.Timer(0.25, self._tick)
            self._timer.daemon = True
            self._timer.start()

    def close(self):
        self._close()
        super().close()
