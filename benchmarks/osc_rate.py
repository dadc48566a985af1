"""OSC frames delivered per second at 50 fps with the instrument on, and how evenly they leave.

    python benchmarks/osc_rate.py [--seconds S]

The engine runs live (its 50 fps clock) with the instrument rendering every frame and an `OscBridge`
sending each frame to a receiver on loopback, which timestamps every ``/workbench/frame`` message.
Printed: frames per second received, frames dropped (gaps in the frame indices), and the jitter, the
difference between consecutive arrivals and the 20 ms frame period, as p50 / p99 / max. Goal (60 s): no
frame dropped, jitter p99 ≤ 5 ms. Then what sending one frame costs (CPU time): the live clock's thread (the
encoding, the send), the stepping thread (the frame's share of its step's world rotations, worked out
by `OscBridge.on_step` for the step's four frames at once), against the world rotations worked out frame
by frame on the clock's thread; and the encoding of its three messages alone, against python-osc's
message builder, in the same run.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import tempfile
import threading
import time

import numpy as np
from pythonosc import osc_message_builder, osc_packet

import workbench as wb
from workbench.devices.osc import OscBridge, OscSender, _message, world_rotations


def built_by_python_osc(address: str, values) -> bytes:
    """The baseline: python-osc's builder, as the sender used it before it encoded messages itself."""
    builder = osc_message_builder.OscMessageBuilder(address=address)
    for v in values:
        builder.add_arg(*((int(v), "i") if isinstance(v, (int, np.integer)) else (float(v), "f")))
    return builder.build().dgram


def microseconds(work, n: int = 1000) -> float:
    """CPU time of this thread per call of ``work(k)``."""
    start = time.thread_time()
    for k in range(n):
        work(k)
    return (time.thread_time() - start) / n * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    os.environ.setdefault("PUPPETEER_CACHE", tempfile.mkdtemp())
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(0.2)
    arrivals: list[tuple[float, int]] = []
    done = threading.Event()

    def receive():
        while not done.is_set():
            try:
                data = receiver.recv(65536)
            except socket.timeout:
                continue
            now = time.perf_counter()
            for m in osc_packet.OscPacket(data).messages:
                if m.message.address == "/workbench/frame":
                    arrivals.append((now, m.message.params[0]))

    thread = threading.Thread(target=receive, daemon=True)
    thread.start()
    motion = wb.load_motion("deepmimic:dance_b")
    engine = wb.Engine(wb.load_model(), motion)
    instrument = wb.Instrument(motion.skeleton)
    engine.add_listener(lambda index, rotations, positions: instrument.render(positions[None]))
    engine.set_reach("right_hand", (30.0, 20.0, 40.0))  # position control on, so the steps do real work
    with OscBridge(engine, instrument, send=receiver.getsockname(), listen=None) as bridge:
        engine.start()
        time.sleep(args.seconds)
        engine.stop()
    time.sleep(0.3)
    done.set()
    thread.join()
    times = np.array([t for t, _ in arrivals])
    indices = np.array([i for _, i in arrivals])
    expected = indices.max() - indices.min() + 1
    jitter = np.abs(np.diff(times) * 1e3 - 20.0)
    print(f"seconds           {times[-1] - times[0]:.1f}")
    print(f"frames received   {len(indices)} ({len(indices) / (times[-1] - times[0]):.2f} per second)")
    print(
        f"frames dropped    {expected - len(np.unique(indices))}   (goal 0; OSC messages sent {bridge.sent}, send errors {bridge.sender.send_errors})"
    )
    print(f"strikes sent      {instrument.exciter.strikes}")
    print(
        f"jitter            p50 {np.percentile(jitter, 50):.2f} ms, p99 {np.percentile(jitter, 99):.2f} ms, max {jitter.max():.2f} ms   (goal p99 <= 5)"
    )
    rotations, positions, skeleton = motion.rotations, motion.positions(), motion.skeleton
    world = world_rotations(rotations, skeleton)
    sender = OscSender(receiver.getsockname())
    n = len(rotations)
    clock = microseconds(lambda k: sender.send_frame(k, rotations[k % n], positions[k % n], skeleton, world[k % n]))
    step = microseconds(lambda k: world_rotations(rotations[4 * k % (n - 4) :][:4], skeleton), 250) / 4
    alone = microseconds(lambda k: sender.send_frame(k, rotations[k % n], positions[k % n], skeleton))
    sender.close()
    messages = [
        ("/mocap/0/joint/pos_world", positions[0].astype(np.float32).reshape(-1)),
        ("/mocap/0/joint/rot_world", world[0].astype(np.float32).reshape(-1)),
        ("/workbench/frame", [12345]),
    ]
    ours, theirs = (
        microseconds(lambda k, encode=encode: [encode(a, v) for a, v in messages]) for encode in (_message, built_by_python_osc)
    )
    print(
        f"one frame out     {clock:.0f} us of the clock's thread, and {step:.0f} us of the stepping thread for its share of its"
        f" step's world rotations (worked out frame by frame on the clock's thread: {alone:.0f} us)"
    )
    print(
        f"                  its three messages encoded in {ours:.1f} us (python-osc's builder: {theirs:.0f} us, {theirs / ours:.0f}x)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
