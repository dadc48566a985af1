"""The live sensor's poll rate and its sensor-to-target latency, against the simulator over a pty.

    python benchmarks/sensor_rate.py [--seconds S]

Poll rate: readings per second the reader thread gets from the simulated BNO055 at 115200 baud, in
UART register mode (each poll: the quaternion and CALIB_STAT, answers paced at the baud rate) and in
text-line mode (goal ≥ 90 Hz). Latency: the simulated wearer switches between two filters every
0.5 s; the time from each switch to the engine's position-control target changing (measured by an
engine watcher), printed as p50 / p99 / max. It adds the poll period, the serial transfer and the
mapping; the engine then uses the new target at its next step (at most one 80 ms hop later). Last, what
mapping one reading onto the cylinder costs the reader thread (`SensorMapping.aim`, 100 times a second),
against the pointing direction worked out by its three quaternion products, as it was until 2026-12-18.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

import workbench as wb
from workbench.core.instrument.sensor_mapping import SENSOR_TO_WORLD, SensorMapping
from workbench.core.quat import quat_conj, quat_mul, quat_rotate
from workbench.devices.bno055 import euler_to_quat
from workbench.devices.bno055_sim import Bno055Simulator
from workbench.devices.sensor import Sensor, SensorDriver

SWITCH_S = 0.5


def poll_rate(protocol: str, seconds: float) -> float:
    with Bno055Simulator(protocol=protocol) as sim, Sensor(sim.port, protocol=protocol) as sensor:
        deadline = time.monotonic() + 10
        while sensor.status != "connected" and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)
        n0, t0 = sensor.readings, time.monotonic()
        time.sleep(seconds)
        return (sensor.readings - n0) / (time.monotonic() - t0)


def latency(seconds: float) -> np.ndarray:
    # heading 0° or 72° (forward, or two filters to the right), switching every SWITCH_S seconds
    def wearer(t):
        return euler_to_quat(72.0 * (int(t / SWITCH_S) % 2), 0.0, 0.0)

    os.environ.setdefault("PUPPETEER_CACHE", tempfile.mkdtemp())
    engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))
    changes: list[float] = []
    last = [None]

    def watch(controls):
        target = tuple(controls.reaches[0].target) if controls.reaches else None
        if target != last[0]:
            last[0] = target
            changes.append(time.monotonic())

    engine.watch(watch)
    with Bno055Simulator(wearer) as sim, Sensor(sim.port, protocol="uart") as sensor:
        driver = SensorDriver(sensor, engine).start()
        time.sleep(seconds)
        driver.stop()
        started = sim._started
    switches = started + SWITCH_S * np.arange(1, int(seconds / SWITCH_S) + 1)
    delays = []
    for s in switches:
        after = [c for c in changes if c >= s]
        if after and after[0] - s < SWITCH_S:
            delays.append(after[0] - s)
    return np.array(delays) * 1e3


def mapping_cost(n: int = 2000) -> tuple[float, float]:
    """CPU microseconds a reading: `SensorMapping.aim`, and the quaternion chain that `direction` replaces."""
    mapping, readings = SensorMapping(), np.random.default_rng(0).normal(size=(n, 4))
    mapping.set_zero(euler_to_quat(30.0, 10.0, -5.0))
    x_axis = np.array([1.0, 0.0, 0.0])

    def by_quaternions(q):
        relative = quat_mul(quat_conj(mapping.zero), q / np.linalg.norm(q))
        return quat_rotate(quat_mul(quat_mul(SENSOR_TO_WORLD, relative), quat_conj(SENSOR_TO_WORLD)), x_axis)

    costs = []
    for work in (mapping.aim, by_quaternions):
        start = time.thread_time()
        for q in readings:
            work(q)
        costs.append((time.thread_time() - start) / n * 1e6)
    return costs[0], costs[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    uart = poll_rate("uart", args.seconds)
    text = poll_rate("text", args.seconds)
    print(f"poll rate, UART registers @115200: {uart:6.1f} Hz   (goal >= 90)")
    print(f"poll rate, text lines     @115200: {text:6.1f} Hz   (the simulator prints 100 lines/s)")
    ms = latency(args.seconds)
    print(
        f"sensor-to-target latency: p50 {np.percentile(ms, 50):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms, "
        f"max {ms.max():.1f} ms over {len(ms)} switches"
    )
    aim, chain = mapping_cost()
    print(f"mapping a reading: {aim:.0f} us (its direction by quaternion products alone: {chain:.0f} us, {chain / aim:.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
