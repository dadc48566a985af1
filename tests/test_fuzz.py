"""Fuzzing (hypothesis): every reader and parser that takes input from outside — BVH and DeepMimic files
(real files, mutated), the model card, the sensor's UART answers and text lines, OSC packets and
arguments — either accepts the input or raises the project's own documented error. No other exception,
no hang (each input has a deadline).

``WORKBENCH_FUZZ_EXAMPLES`` sets the inputs per target (default 100 here; docs/results.md reports a
run of 10,000 each).
"""

import os
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import workbench as wb
from workbench.core.errors import WorkbenchError
from workbench.core.model.trained import load_model
from workbench.core.motion.bvh import read_bvh
from workbench.core.motion.deepmimic import read_deepmimic

EXAMPLES = int(os.environ.get("WORKBENCH_FUZZ_EXAMPLES", "100"))
# the short run in CI is the same every time (derandomized); a long run set by the variable explores anew
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=5000,
    suppress_health_check=list(HealthCheck),
    derandomize="WORKBENCH_FUZZ_EXAMPLES" not in os.environ,
    database=None,
)


@st.composite
def mutated(draw, original: bytes):
    """A real file with a few edits: bytes flipped, spans deleted, duplicated or replaced, a truncation."""
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 6))):
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        kind = draw(st.sampled_from(["flip", "delete", "insert", "duplicate", "truncate", "number"]))
        if kind == "flip":
            data[at] = draw(st.integers(0, 255))
        elif kind == "delete":
            del data[at : at + draw(st.integers(1, 40))]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=20))
        elif kind == "duplicate":
            span = bytes(data[at : at + draw(st.integers(1, 200))])
            data[at:at] = span
        elif kind == "truncate":
            del data[at:]
        else:
            data[at:at] = draw(
                st.sampled_from([b" nan ", b" inf ", b" -1e309 ", b" 1e308 ", b" 0 ", b" -7 ", b"\n", b" }", b" ]"])
            )
    return bytes(data)


def small_bvh() -> bytes:
    """The first 40 frames of a real CMU capture (Debian's assimp-testmodels), as a small BVH."""
    text = Path("/usr/share/assimp/models/BVH/01_01.bvh").read_text()
    head, motion = text.split("MOTION", 1)
    lines = motion.strip().splitlines()
    return (head + "MOTION\nFrames: 40\n" + lines[1] + "\n" + "\n".join(lines[2:42]) + "\n").encode()


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def test_bvh_reader(cmu_dir, scratch):
    original = small_bvh()
    path = scratch / "fuzz.bvh"

    @FUZZ
    @given(mutated(original))
    def check(data):
        path.write_bytes(data)
        try:
            read_bvh(path)
        except WorkbenchError:
            pass

    check()


def test_deepmimic_reader(scratch, pybullet_clips):
    original = pybullet_clips["dance_a"].read_bytes()
    path = scratch / "fuzz.txt"

    @FUZZ
    @given(mutated(original))
    def check(data):
        path.write_bytes(data)
        try:
            read_deepmimic(path)
        except WorkbenchError:
            pass

    check()


def test_model_card_reader(scratch):
    folder = scratch / "model"
    shutil.copytree(wb.core.model.trained.DEFAULT_MODEL, folder, ignore=shutil.ignore_patterns("checkpoint.pt"))
    original = (folder / "card.json").read_bytes()

    @FUZZ
    @given(mutated(original))
    def check(data):
        (folder / "card.json").write_bytes(data)
        try:
            load_model(folder)
        except WorkbenchError:
            pass

    check()


class Line:
    """A serial line that answers every request with the next fuzzed bytes (pyserial's read semantics:
    at most n bytes, fewer when the line runs dry)."""

    def __init__(self, data: bytes):
        self.data = bytearray(data)

    def reset_input_buffer(self):
        pass

    def write(self, frame):
        return len(frame)

    def read(self, n):
        out, self.data = bytes(self.data[:n]), self.data[n:]
        return out


@st.composite
def uart_answers(draw):
    """Byte streams near what a BNO055 says: well-formed answers with odd lengths and values, error codes,
    and noise, in any order."""
    parts = []
    for _ in range(draw(st.integers(1, 8))):
        kind = draw(st.sampled_from(["read", "status", "noise", "quat"]))
        if kind == "read":
            parts.append(bytes([0xBB, draw(st.integers(0, 255))]) + draw(st.binary(max_size=30)))
        elif kind == "status":
            parts.append(bytes([0xEE, draw(st.integers(0, 255))]))
        elif kind == "quat":
            parts.append(b"\xbb\x08" + struct.pack("<4h", *draw(st.lists(st.integers(-32768, 32767), min_size=4, max_size=4))))
        else:
            parts.append(draw(st.binary(max_size=20)))
    return b"".join(parts)


def test_sensor_uart_answers():
    from workbench.devices.bno055 import Bno055Uart

    @FUZZ
    @given(uart_answers())
    def check(data):
        chip = Bno055Uart(Line(data))
        for action in (chip.begin, chip.poll, chip.poll):
            try:
                reading = action()
            except WorkbenchError:
                continue
            if action == chip.poll:
                assert np.isfinite(reading.quat).all() and abs(np.linalg.norm(reading.quat) - 1) < 1e-9

    check()


def test_sensor_text_lines():
    from workbench.devices.bno055 import parse_text_line

    words = st.sampled_from(
        ["X:", "Y:", "Z:", "Orientation:", "Quaternion:", "Calibration:", "Sys:", "G:", "A:", "M:", ",", " ", "\t"]
    )
    numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(str), st.integers(-(10**30), 10**30).map(str))

    @FUZZ
    @given(st.one_of(st.text(max_size=120), st.lists(st.one_of(words, numbers), max_size=14).map(" ".join)))
    def check(line):
        quat, calibration = parse_text_line(line)
        if quat is not None:
            assert np.isfinite(quat).all() and abs(np.linalg.norm(quat) - 1) < 1e-9
        if calibration is not None:
            assert all(0 <= level <= 3 for level in calibration)

    check()


def test_osc_packets_and_arguments(dance_a, tmp_path, monkeypatch):
    pytest.importorskip("pythonosc")
    from pythonosc.osc_message_builder import OscMessageBuilder

    from workbench.devices.osc import ADDRESSES, OscBridge

    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    engine = wb.Engine(wb.load_model(), dance_a)
    bridge = OscBridge(engine, wb.Instrument(dance_a.skeleton), send=None, listen=None)
    arguments = st.lists(
        st.one_of(
            st.integers(-(2**31), 2**31 - 1),
            st.floats(width=32),
            st.text(max_size=12),
            st.sampled_from(["right_hand", "left_shoulder", "deepmimic:dance_b", "noise"]),
        ),
        max_size=8,
    )

    @FUZZ
    @given(st.sampled_from([a.path for a in ADDRESSES] + ["/nope", "/workbench"]), arguments, st.binary(max_size=64))
    def check(address, args, noise):
        builder = OscMessageBuilder(address=address)
        for a in args:
            builder.add_arg(a)
        try:
            dgram = builder.build().dgram
        except Exception:  # python-osc's builder parses what it built, and chokes on strings with NULs
            dgram = b""
        bridge.handle_packet(dgram)  # a well-formed message with any arguments
        bridge.handle_packet(noise)  # and bytes that are not OSC at all
        frames = engine.step()
        assert np.isfinite(frames.positions).all()

    check()
