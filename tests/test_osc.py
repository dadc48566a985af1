"""OSC over real UDP on loopback: control messages in, pose frames out, malformed packets survived; the
address table in the docs is the code's."""

import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.core.fk import forward_kinematics_with_rotations

pytest.importorskip("pythonosc")  # the [osc] extra; the test extra installs it
from pythonosc import osc_packet  # noqa: E402
from pythonosc.udp_client import SimpleUDPClient  # noqa: E402

from workbench.devices.osc import ADDRESSES, OscBridge, address_table, document  # noqa: E402


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def listener():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    yield s
    s.close()


def receive(sock, count, timeout=5.0):
    """The next ``count`` OSC messages, as (address, params)."""
    out, deadline = [], time.monotonic() + timeout
    while len(out) < count and time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except socket.timeout:
            continue
        out += [(m.message.address, m.message.params) for m in osc_packet.OscPacket(data).messages]
    return out


def wait_for(condition, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.01)
    return condition()


@pytest.fixture
def bench(dance_a, listener):
    engine = wb.Engine(wb.load_model(), dance_a)
    instrument = wb.Instrument(dance_a.skeleton)
    with OscBridge(engine, instrument, send=listener.getsockname(), listen=("127.0.0.1", 0)) as bridge:
        yield engine, instrument, bridge, SimpleUDPClient(*bridge.listen_on)


def test_control_messages_in_change_the_engine_and_the_instrument(bench):
    engine, instrument, bridge, client = bench
    client.send_message("/workbench/orientation", ["right_shoulder", 0.0, 0.0, -120.0])
    client.send_message("/workbench/orientation/iterations", [8, 3])
    client.send_message("/workbench/reach", ["left_hand", 30.0, 40.0, -40.0, 10, 0.5])
    client.send_message("/workbench/playhead/range", [10, 60])
    client.send_message("/workbench/latent/walk", 0.05)
    client.send_message("/workbench/instrument/t60", 2.5)
    client.send_message("/workbench/instrument/kind", "noise")
    client.send_message("/workbench/playhead/clip", "deepmimic:dance_b")
    assert wait_for(lambda: bridge.applied == 8), (bridge.applied, bridge.last_problem)
    c = engine.controls
    np.testing.assert_allclose(c.orientation.quat, wb.quat.quat_from_euler((0, 0, -120), "XYZ"), atol=1e-9)
    assert (c.enc, c.int) == (8, 3) and c.random_walk == pytest.approx(0.05)
    (r,) = c.reaches
    assert r.name == "left_hand" and tuple(r.target) == (30, 40, -40) and (r.png, r.sca) == (10, 0.5)
    assert instrument.bank.config.t60 == pytest.approx(2.5) and instrument.exciter.config.kind == "noise"
    assert engine.motion.source == "deepmimic:dance_b"
    client.send_message("/workbench/reach/off", "left_hand")
    client.send_message("/workbench/orientation/off", [])
    assert wait_for(lambda: engine.controls.reaches == () and engine.controls.orientation is None)


def test_pose_frames_out_match_the_engine(bench, listener, dance_a):
    engine, _, bridge, _ = bench
    frames = engine.step()
    bridge.on_frame(frames.first, frames.rotations[0], frames.positions[0])
    got = dict(receive(listener, 3))
    positions = np.asarray(got["/mocap/0/joint/pos_world"]).reshape(-1, 3)
    np.testing.assert_allclose(positions, frames.positions[0], atol=1e-3)  # float32 on the wire
    _, world = forward_kinematics_with_rotations(frames.rotations[:1], dance_a.skeleton.offsets, dance_a.skeleton.parents)
    rotations = np.asarray(got["/mocap/0/joint/rot_world"]).reshape(-1, 4)
    assert rotations.shape == (len(dance_a.skeleton.names), 4)
    np.testing.assert_allclose(rotations[: dance_a.skeleton.n_joints], np.asarray(world)[0], atol=1e-6)
    assert got["/workbench/frame"] == [frames.first]


def test_the_world_rotations_sent_are_the_frames_own_whether_a_step_gave_them_or_not(bench, listener, dance_a):
    """The bridge works out a step's world rotations at once, on the stepping thread; a frame no step gave
    (a held pose, or one whose index a step gave with another pose) still goes out with its own."""
    engine, _, bridge, _ = bench
    skeleton = dance_a.skeleton
    frames = engine.step()
    held = engine.held((dance_a.rotations[40], dance_a.positions()[40]))
    for index, rotations in [
        (frames.first + 3, frames.rotations[3]),
        (held.first, held.rotations[0]),
        (frames.first + 1, dance_a.rotations[7]),
    ]:
        bridge.on_frame(index, rotations, dance_a.positions()[0])
        got = dict(receive(listener, 3))
        _, world = forward_kinematics_with_rotations(rotations[None], skeleton.offsets, skeleton.parents)
        sent = np.asarray(got["/mocap/0/joint/rot_world"]).reshape(-1, 4)
        np.testing.assert_allclose(sent[: skeleton.n_joints], np.asarray(world)[0], atol=1e-6)
        assert got["/workbench/frame"] == [index]


def test_live_the_frames_keep_coming_and_control_changes_are_announced(bench, listener):
    engine, _, bridge, client = bench
    engine.start()
    try:
        client.send_message("/workbench/reach/target", ["right_hand", 10.0, 20.0, 30.0])
        got = receive(listener, 120, timeout=6)
    finally:
        engine.stop()
    addresses = [a for a, _ in got]
    assert addresses.count("/mocap/0/joint/pos_world") >= 30
    announced = [json.loads(p[0]) for a, p in got if a == "/workbench/controls"]
    assert announced and announced[-1]["reaches"][0]["target"] == [10.0, 20.0, 30.0]


def test_malformed_wrong_typed_refused_and_unknown_messages_are_survived(bench):
    engine, _, bridge, client = bench
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    not_utf8 = b"/workbench/playhead/clip\x00\x00\x00\x00,s\x00\x00\x80\x00\x00\x00"  # found by the fuzzer
    for packet in (
        b"",
        b"\x00garbage",
        b"/workbench/reach\x00\x00\x00\x00,fff",
        b"#bundle\x00" + b"\xff" * 20,
        bytes(range(256)),
        not_utf8,
    ):
        raw.sendto(packet, bridge.listen_on)
    client.send_message("/workbench/latent/walk", "fast")  # wrong type
    client.send_message("/workbench/orientation/iterations", [2, 5])  # int > enc: refused by the engine
    client.send_message("/workbench/orientation", ["no_such_joint", 0.0, 0.0, 0.0])
    client.send_message("/no/such/address", 1)
    client.send_message("/workbench/latent/walk", 0.1)  # and a good one still works after all that
    assert wait_for(lambda: engine.controls.random_walk == pytest.approx(0.1)), bridge.last_problem
    assert bridge.malformed >= 5 and bridge.rejected == 3 and bridge.unknown == 1
    assert engine.controls.enc == 1 and engine.controls.orientation is None  # nothing half-applied


def test_the_listener_is_on_loopback_by_default():
    from workbench.devices.osc import DEFAULT_LISTEN, DEFAULT_SEND

    assert DEFAULT_LISTEN == ("127.0.0.1", 9002) and DEFAULT_SEND == ("127.0.0.1", 9004)


def test_the_docs_address_table_is_generated_from_the_code():
    doc = (Path(__file__).parents[1] / "docs" / "osc.md").read_text()
    assert doc == document(), "docs/osc.md is stale: python -m workbench.devices.osc > docs/osc.md"
    assert address_table() in doc and len(ADDRESSES) == doc.count("| `/workbench/")


def test_the_sensor_mapping_is_switched_on_and_off_over_osc(dance_a, listener):
    pytest.importorskip("serial")
    from workbench.devices.bno055_sim import Bno055Simulator
    from workbench.devices.sensor import Sensor, SensorDriver

    engine = wb.Engine(wb.load_model(), dance_a)
    with Bno055Simulator() as sim, Sensor(sim.port) as sensor:
        driver = SensorDriver(sensor, engine)
        with OscBridge(engine, sensor_driver=driver, send=listener.getsockname(), listen=("127.0.0.1", 0)) as bridge:
            client = SimpleUDPClient(*bridge.listen_on)
            client.send_message("/workbench/sensor/drive", 1)
            assert wait_for(lambda: [r.name for r in engine.controls.reaches] == ["right_hand"], timeout=8), bridge.last_problem
            client.send_message("/workbench/sensor/drive", 0)
            assert wait_for(lambda: engine.controls.reaches == ()) and not driver.active


def test_messages_out_are_byte_for_byte_what_python_osc_builds():
    """The sender encodes OSC itself (python-osc's builder parses each message it builds, too slow for the
    live clock); the bytes must be the builder's for every kind of argument it sends."""
    from pythonosc.osc_message_builder import OscMessageBuilder

    from workbench.devices.osc import _message

    def built(address, values):
        builder = OscMessageBuilder(address=address)
        for v in values:
            builder.add_arg(
                *((v, "s") if isinstance(v, str) else (int(v), "i") if isinstance(v, (int, np.integer)) else (float(v), "f"))
            )
        return builder.build().dgram

    poses = np.random.default_rng(3).normal(size=(2, 60)).astype(np.float32)
    for address, values in [
        ("/workbench/frame", [123456]),
        ("/workbench/instrument/strike", [np.int64(17), 0.25]),
        ("/workbench/controls", ['{"reaches": []}']),
        ("/x", ["left_hand", -2, 1.5, "é"]),
        ("/abc", []),
        ("/mocap/0/joint/pos_world", poses[0]),
        ("/mocap/0/joint/rot_world", poses[1].astype(np.float64)),
    ]:
        assert _message(address, values) == built(address, values), address
