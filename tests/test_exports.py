"""What a session leaves behind, opened with readers that are not ours: the motion as BVH (bvhio, a
PyPI BVH reader, as Blender's importer would read it), the sound as WAV (the standard library's wave),
the stick figure as GIF (Pillow); and `puppeteer perform --osc` / `puppeteer serve` over real UDP."""

import json
import shutil
import socket
import subprocess
import sys
import threading
import time
import wave

import numpy as np
import pytest

import workbench as wb
from workbench.devices.pty_port import PtyPort

pytest.importorskip("pythonosc")
from pythonosc import osc_packet  # noqa: E402
from pythonosc.udp_client import SimpleUDPClient  # noqa: E402


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


def puppeteer(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "workbench.cli", *args], capture_output=True, text=True, timeout=timeout)


def udp_listener():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    return s


def drain(sock, seconds):
    got, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except socket.timeout:
            continue
        got += [(m.message.address, m.message.params) for m in osc_packet.OscPacket(data).messages]
    return got


@pytest.mark.slow
def test_exports_open_with_independent_readers(tmp_path):
    import bvhio
    from PIL import Image

    out = tmp_path / "show"
    run = puppeteer("perform", "--motion", "deepmimic:dance_b", "--seconds", "2", "--instrument", "--gif", "--out", str(out))
    assert run.returncode == 0, run.stderr
    bvh = bvhio.readAsBvh(str(out / "motion.bvh"))
    assert bvh.FrameCount == 100 and abs(bvh.FrameTime - 0.02) < 1e-9
    assert len(bvh.Root.layout()) == 13  # the humanoid's rotating joints (bvhio does not list end sites)
    with wave.open(str(out / "audio.wav")) as w:
        assert (w.getnchannels(), w.getframerate(), w.getsampwidth(), w.getnframes()) == (2, 48_000, 2, 2 * 48_000)
    gif = Image.open(out / "motion.gif")
    assert gif.n_frames == 50  # every second frame of 100
    gif.seek(25)
    assert np.asarray(gif.convert("L")).std() > 5  # a figure, not a blank page


def test_mp4_needs_ffmpeg_and_says_so(tmp_path):
    run = puppeteer("perform", "--seconds", "0.5", "--mp4", "--out", str(tmp_path / "o"))
    if shutil.which("ffmpeg"):
        assert run.returncode == 0 and (tmp_path / "o" / "motion.mp4").stat().st_size > 1000
    else:
        assert run.returncode == 2 and "ffmpeg" in run.stderr and "Traceback" not in run.stderr


@pytest.mark.slow
def test_perform_plays_the_performance_out_over_osc_in_real_time(tmp_path):
    listener = udp_listener()
    host, port = listener.getsockname()
    began = time.monotonic()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "perform",
            "--seconds",
            "1.6",
            "--osc",
            f"{host}:{port}",
            "--out",
            str(tmp_path / "o"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    got = []
    while proc.poll() is None:
        got += drain(listener, 0.5)
    got += drain(listener, 0.3)
    assert proc.returncode == 0, proc.stderr.read()
    frames = [p[0] for a, p in got if a == "/workbench/frame"]
    assert frames == list(range(80))
    positions = [np.asarray(p).reshape(-1, 3) for a, p in got if a == "/mocap/0/joint/pos_world"]
    written = wb.load_motion(tmp_path / "o" / "motion.bvh").positions()
    np.testing.assert_allclose(positions[40], written[40], atol=0.05)  # BVH keeps 6 decimals of degrees
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["osc_frames_sent"] == 80
    assert time.monotonic() - began > 1.6  # paced at 50 frames a second


def test_serve_stops_the_sensor_and_the_midi_input_it_started_when_the_osc_port_is_taken(capsys):
    """OSC starts after the sensor and the MIDI input: its port in use is said in one line, and the two
    started before it are stopped (their threads end, the serial ports are let go)."""
    from workbench import cli
    from workbench.devices.bno055_sim import Bno055Simulator

    controller = PtyPort("ttyMIDI")
    controller.plug()
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    port = taken.getsockname()[1]
    try:
        with Bno055Simulator() as sim:
            code = cli.main(
                [
                    "serve",
                    "--seconds",
                    "5",
                    "--no-sound",
                    "--sensor",
                    sim.port,
                    "--midi",
                    f"serial:{controller.path}",
                    "--osc-listen",
                    f"127.0.0.1:{port}",
                ]
            )
            left = [t.name for t in threading.enumerate() if t.name in ("workbench-sensor", "workbench-midi", "workbench-engine")]
    finally:
        taken.close()
        controller.remove()
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("puppeteer serve: ") and len(err.strip().splitlines()) == 1, err
    assert f"cannot listen for OSC on 127.0.0.1:{port}" in err, err
    assert left == [], left


@pytest.mark.slow
def test_serve_runs_live_with_osc_in_and_out_and_a_midi_controller():
    controller = PtyPort("ttyMIDI")
    controller.plug()
    listener = udp_listener()
    host, port = listener.getsockname()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        control_port = s.getsockname()[1]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "serve",
            "--seconds",
            "10",
            "--no-sound",
            "--osc-listen",
            f"127.0.0.1:{control_port}",
            "--osc-send",
            f"{host}:{port}",
            "--midi",
            f"serial:{controller.path}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not drain(listener, 0.1) and time.monotonic() < deadline and proc.poll() is None:
            pass  # starting up: the model, the kernel's compilation
        got = drain(listener, 1.0)
        assert [a for a, _ in got].count("/mocap/0/joint/pos_world") > 40, (
            proc.stderr.read() if proc.poll() is not None else got[:3]
        )
        client = SimpleUDPClient("127.0.0.1", control_port)
        client.send_message("/workbench/reach", ["right_hand", 10.0, 20.0, 30.0, 20, 1.0])
        client._sock.sendto(b"\x00not osc at all", ("127.0.0.1", control_port))
        got = drain(listener, 1.5)
        announced = [json.loads(p[0]) for a, p in got if a == "/workbench/controls"]
        assert announced and announced[-1]["reaches"][0]["target"] == [10.0, 20.0, 30.0]
        assert [a for a, _ in got].count("/mocap/0/joint/pos_world") > 40  # still dancing after the garbage
        for value in (0, 64, 127):  # the master fader (CC 6 in the default mapping)
            controller.write(bytes([0xB0, 6, value]))
    finally:
        out, err = proc.communicate(timeout=30)
        controller.remove()
    assert proc.returncode == 0, err
    last = out.splitlines()[-1]
    assert "serving: OSC in on 127.0.0.1" in out and "refused 1" in last and "MIDI connected, 3 messages" in last, out
