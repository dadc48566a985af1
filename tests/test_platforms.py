"""Any laptop in the room: the wheels-only check over every system and Python (benchmarks/platforms.py),
and what is POSIX- or Linux-only degrading on the other systems with a clear message and nothing lost
(the training's priority, the simulated sensor, serial port names), as those systems would have it."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import workbench as wb
from workbench.core.errors import SensorError
from workbench.core.training import process as training_process
from workbench.devices import bno055_sim

pytestmark = [pytest.mark.slow]

ROOT = Path(__file__).parents[1]


@pytest.mark.skipif(
    importlib.util.find_spec("uv") is None and not os.environ.get("CI"), reason="uv is missing (the [test] extra has it)"
)
def test_every_system_and_python_installs_the_workbench_from_wheels():
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "platforms.py")], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stdout + done.stderr
    rows = [line for line in done.stdout.splitlines() if line.startswith("| ") and "Python" not in line]
    assert len(rows) == 5 * 4, done.stdout
    for row in rows:
        core, app = row.split(" | ")[2:4]
        assert core == app == "wheels", row  # the workbench opens on every laptop
    assert "left out by a marker: python-rtmidi" in done.stdout  # 3.13: MIDI over serial only, as the README says


@pytest.mark.parametrize(
    "system, words",
    [
        ("linux", "in the idle scheduling class"),
        ("darwin", "at nice 19 in the background band"),
        ("win32", "in Windows' idle priority class"),
    ],
)
def test_the_training_runs_below_the_dancer_on_every_system(monkeypatch, system, words):
    if system != "linux":
        monkeypatch.delattr(os, "sched_setscheduler", raising=False)
    if system == "darwin":
        monkeypatch.setattr(os, "PRIO_DARWIN_BG", 0x1000, raising=False)
    if system == "win32":
        monkeypatch.setattr(os, "name", "nt")
    options, said = training_process.lowered_priority()
    assert said == words
    if system == "win32":  # no preexec_fn, no sessions: a priority class at creation
        assert options == {"creationflags": 0x40 | 0x200}
    else:
        assert options == {"start_new_session": True, "preexec_fn": training_process._lower_priority}


def test_the_simulated_sensor_says_where_it_cannot_run(monkeypatch, dance_a, model):
    from workbench.cli import main
    from workbench.widgets.sensor_panel import SIMULATOR, SensorPanel

    monkeypatch.setattr(bno055_sim, "AVAILABLE", False)
    with pytest.raises(SensorError, match="pseudo-terminal, which Windows does not have"):
        bno055_sim.Bno055Simulator()
    assert main(["sensor-sim", "--seconds", "0"]) == 2
    panel = SensorPanel(wb.Engine(model, dance_a))
    try:
        assert SIMULATOR not in panel.port.options and "Windows does not have" in panel.state.value
        assert "Windows does not have" in panel.port.tooltip
    finally:
        panel.close()


def test_the_port_box_names_ports_as_this_system_does(monkeypatch):
    import importlib

    import workbench.widgets.sensor_panel as sensor_panel

    for system, example in (("win32", "COM3"), ("darwin", "/dev/cu."), ("linux", "/dev/ttyUSB0")):
        monkeypatch.setattr(sys, "platform", system)
        assert example in importlib.reload(sensor_panel).PORT_EXAMPLE
    monkeypatch.undo()
    importlib.reload(sensor_panel)
