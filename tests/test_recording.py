"""Nothing lost: a performance recorded live is written incrementally, so that killing the process
mid-recording leaves a valid BVH, WAV and session file up to the last second."""

import json
import signal
import subprocess
import sys
import time
import wave

import numpy as np
import pytest

import workbench as wb
from workbench.core.performance.recording import BvhStream, WavStream
from workbench.core.performance.session import load_session


def test_streams_are_valid_after_every_flush(tmp_path, dance_a):
    bvh = BvhStream(tmp_path / "m.bvh", dance_a.skeleton, 50)
    wav = WavStream(tmp_path / "a.wav")
    for k in range(3):
        bvh.flush(dance_a.rotations[10 * k : 10 * (k + 1)], dance_a.root_positions[10 * k : 10 * (k + 1)])
        wav.flush(np.full((4800, 2), 0.25 * k))
        back = wb.load_motion(tmp_path / "m.bvh")  # read while still open, as after a crash
        assert back.n_frames == 10 * (k + 1)
        with wave.open(str(tmp_path / "a.wav")) as w:
            assert w.getnframes() == 4800 * (k + 1)
    np.testing.assert_allclose(np.abs((back.rotations * dance_a.rotations[:30]).sum(-1)), 1.0, atol=1e-6)
    bvh.close()
    wav.close()


@pytest.mark.slow
def test_a_killed_show_leaves_readable_files(tmp_path):
    pytest.importorskip("pythonosc")
    out = tmp_path / "show"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "serve",
            "--no-sound",
            "--record",
            str(out),
            "--osc-listen",
            "127.0.0.1:0",
            "--osc-send",
            "127.0.0.1:9",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            session = out / "session.json"
            if session.exists() and json.loads(session.read_text())["steps"] > 50:  # about 4 s in
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read()
    finally:
        proc.send_signal(signal.SIGKILL)  # no clean-up, no flush: as a crash or a killed kernel
        proc.wait()
    motion = wb.load_motion(out / "motion.bvh")
    assert motion.n_frames >= 150 and np.isfinite(motion.rotations).all()
    with wave.open(str(out / "audio.wav")) as w:
        seconds = w.getnframes() / w.getframerate()
        assert w.getnchannels() == 2 and abs(seconds - motion.n_frames / 50) < 1.5
    session = load_session(out / "session.json")
    assert session["steps"] > 50 and session["timeline"][0]["step"] == 0
