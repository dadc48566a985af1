"""The live-sensor panel headless, over the real simulator on a pty: what it shows and offers stays true
through connect, a bad port, unplugging, replugging and disconnect; without pyserial it says how to
install it; and it touches its widgets only from the kernel's event loop."""

import asyncio
import re
import sys
import threading
import time

import pytest

import workbench as wb
from workbench.devices.bno055_sim import Bno055Simulator
from workbench.widgets import SensorPanel

pytest.importorskip("serial")


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def engine(dance_a):
    return wb.Engine(wb.load_model(), dance_a)


@pytest.fixture
def simulator():
    with Bno055Simulator(calibration_seconds=0.5) as sim:
        yield sim


def text(html):
    return re.sub(r"<[^>]+>", "", html)


def shows(panel, condition, timeout=10.0):
    """Refresh the panel until ``condition()`` holds (the sensor's thread works meanwhile)."""
    deadline = time.monotonic() + timeout
    while True:
        panel.refresh()
        if condition() or time.monotonic() > deadline:
            return condition()
        time.sleep(0.05)


def idle(panel):
    """Nothing connected: the button offers to connect, nothing that needs a sensor can be pressed, nothing stale."""
    assert panel.sensor is None and not panel.connect.value and panel.connect.description == "connect"
    assert panel.drives.disabled and panel.zero.disabled and not panel.drives.value
    assert [bar.value for bar in panel.calibration] == [0, 0, 0, 0] and panel.orientation.value == ""


def test_connect_unplug_replug_disconnect(engine, simulator):
    panel = SensorPanel(engine)
    idle(panel)
    assert panel.state.value == "not connected"
    panel.port.value = simulator.port
    panel.connect.value = True
    try:
        assert panel.connect.description == "disconnect"
        assert shows(panel, lambda: "connected" in panel.state.value and all(b.value == 3 for b in panel.calibration)), (
            panel.state.value
        )
        assert simulator.port in panel.state.value and "BNO055 registers" in panel.state.value
        assert not panel.drives.disabled and not panel.zero.disabled
        assert re.search(r"filter \d+, ring \d+ of 10 from the floor", panel.orientation.value), panel.orientation.value
        panel.drives.value = True
        assert shows(panel, lambda: engine.controls.reaches != ())

        simulator.disappear()  # unplugged
        assert shows(panel, lambda: "connection lost" in panel.state.value), panel.state.value
        assert "trying again" in panel.state.value and panel.connect.description == "stop retrying" and panel.connect.value
        assert [bar.value for bar in panel.calibration] == [0, 0, 0, 0] and panel.orientation.value == ""
        assert panel.zero.disabled and not panel.drives.disabled  # the held target can still be let go

        simulator.reappear()
        assert shows(panel, lambda: text(panel.state.value).startswith("connected")), panel.state.value
        assert "reconnected 1 time" in panel.state.value and panel.connect.description == "disconnect"
        assert shows(panel, lambda: all(b.value == 3 for b in panel.calibration) and "filter" in panel.orientation.value)
    finally:
        panel.connect.value = False
    idle(panel)
    assert panel.state.value == "not connected" and engine.controls.reaches == ()


def test_a_port_that_cannot_be_opened_is_named_and_the_button_offers_to_connect_again(engine):
    panel = SensorPanel(engine)
    panel.port.value = "/dev/does-not-exist"
    panel.connect.value = True
    idle(panel)
    assert text(panel.state.value) == (
        "not connected — cannot open /dev/does-not-exist: there is no such port: "
        "check its name, and that the sensor is plugged in"
    )
    panel.port.value = " "
    panel.connect.value = True
    idle(panel)
    assert "choose a port first" in panel.state.value


def test_every_control_says_what_it_is(engine):
    panel = SensorPanel(engine)
    assert [bar.description for bar in panel.calibration] == ["system", "gyroscope", "accelerometer", "magnetometer"]
    controls = [
        panel.port,
        panel.protocol,
        panel.connect,
        panel.drives,
        panel.zero,
        panel.discrete,
        panel.state,
        panel.orientation,
        *panel.calibration,
    ]
    for control in controls:
        assert control.tooltip and control.tooltip.count(". ") == 0 and control.tooltip.endswith("."), control
    assert "uart" in panel.protocol.tooltip and "text" in panel.protocol.tooltip
    assert len(panel.protocol.tooltips) == len(panel.protocol.options)


def test_without_pyserial_the_panel_says_how_to_install_it(engine, monkeypatch):
    monkeypatch.setitem(sys.modules, "serial", None)  # `import serial` fails, as where it is not installed
    panel = SensorPanel(engine)
    assert panel.connect.disabled and panel.drives.disabled and panel.zero.disabled
    assert "needs pyserial" in panel.state.value and "pip install pyserial" in panel.state.value
    assert 'pip install -e ".[app]"' in panel.state.value


def test_the_panel_refreshes_on_the_kernels_event_loop_only(engine, simulator):
    async def session():
        panel = SensorPanel(engine)  # made on the loop's thread, as a kernel's cell makes it
        threads = []
        panel.refresh = lambda: threads.append(threading.get_ident()) or SensorPanel.refresh(panel)
        panel.port.value = simulator.port
        panel.connect.value = True
        await asyncio.sleep(1.5)
        connected = text(panel.state.value)
        panel.connect.value = False
        after = len(threads)
        await asyncio.sleep(0.6)
        return threads, after, connected

    threads, after, connected = asyncio.run(session())
    assert len(threads) >= 4 and set(threads) == {threading.get_ident()}, threads
    assert len(threads) == after  # the repeating refresh ended with the connection
    assert connected.startswith("connected"), connected
    assert not [t for t in threading.enumerate() if isinstance(t, threading.Timer)]
