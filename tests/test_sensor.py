"""The live sensor over a real pseudo-terminal through pyserial, against the BNO055 simulator: the
UART register protocol and the text formats, every injected fault, reconnection, the mapping onto the
filter grid, and the sensor steering the hand."""

import time

import numpy as np
import pytest

import workbench as wb
from workbench.cli import main
from workbench.core.instrument.sensor_mapping import SensorMapping
from workbench.core.quat import quat_angle, quat_from_axis_angle, quat_mul
from workbench.devices.bno055 import Bno055Uart, SensorError, euler_to_quat, parse_text_line, quat_to_heading_roll_pitch
from workbench.devices.bno055_sim import Bno055Simulator, sweep
from workbench.devices.sensor import Sensor, SensorDriver

serial = pytest.importorskip("serial")  # the [sensor] extra; the test extra installs it


def wait_for(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def close_to_simulator(sensor, sim, degrees=5.0):
    """The latest reading is the simulator's orientation of a moment ago (the path moves ~45°/s)."""
    reading = sensor.latest
    q = sim.orientation(reading.time - sim._started)
    return np.degrees(quat_angle(reading.quat, q)) < degrees


def test_uart_client_reads_unit_quaternions_over_a_pty():
    with Bno055Simulator(sweep(period=8.0)) as sim, Sensor(sim.port, protocol="uart") as sensor:
        assert wait_for(lambda: sensor.readings > 50), (sensor.status, sensor.detail)
        assert sensor.status == "connected" and sensor.chip_id == 0xA0 and sensor.active_protocol == "uart"
        assert np.linalg.norm(sensor.latest.quat) == pytest.approx(1.0, abs=1e-6)
        assert close_to_simulator(sensor, sim)
        assert all(0 <= level <= 3 for level in sensor.latest.calibration)
        assert wait_for(lambda: sensor.latest.calibration == (3, 3, 3, 3), timeout=4)  # the wearer calibrated


@pytest.mark.parametrize("text_format", ["xyz", "orientation", "quaternion"])
def test_text_lines_are_detected_and_read(text_format):
    with Bno055Simulator(protocol="text", text_format=text_format) as sim, Sensor(sim.port, protocol="auto") as sensor:
        assert wait_for(lambda: sensor.readings > 30, timeout=8), (sensor.status, sensor.detail)
        assert sensor.active_protocol == "text" and sensor.status == "connected"
        assert close_to_simulator(sensor, sim)
        if text_format != "quaternion":
            assert sensor.latest.calibration is not None


def test_every_fault_is_survived_with_the_right_status():
    with Bno055Simulator() as sim, Sensor(sim.port, protocol="uart") as sensor:
        assert wait_for(lambda: sensor.status == "connected")
        sim.overrun(4)  # an EE 07 storm: retried after flushing, no reading lost to it
        assert wait_for(lambda: sensor.retried >= 4)
        assert sensor.status == "connected"
        sim.garbage(200)  # stray bytes on the line: flushed before the next request
        n = sensor.readings
        assert wait_for(lambda: sensor.readings > n + 10) and sensor.status == "connected"
        sim.garble(1.0)  # a line of noise, as at a wrong baud rate
        assert wait_for(lambda: sensor.status == "bad data"), sensor.status
        assert "not a BNO055 answer" in sensor.detail
        assert wait_for(lambda: sensor.status == "connected", timeout=5)
        sim.stall(1.0)  # the chip stops answering
        assert wait_for(lambda: sensor.status == "no data"), sensor.status
        assert wait_for(lambda: sensor.status == "connected", timeout=5)
        sim.disappear()  # unplugged
        assert wait_for(lambda: sensor.status == "disconnected"), sensor.status
        before = sensor.readings
        time.sleep(0.5)
        assert sensor.readings == before and not sensor.fresh
        sim.reappear()  # plugged in again, the chip back in CONFIG mode: started up again
        assert wait_for(lambda: sensor.status == "connected" and sensor.readings > before + 10, timeout=8), sensor.status
        assert sensor.reconnects == 1 and close_to_simulator(sensor, sim)


def test_text_faults_say_bad_data_and_no_data():
    with Bno055Simulator(protocol="text") as sim, Sensor(sim.port, protocol="text") as sensor:
        assert wait_for(lambda: sensor.status == "connected")
        sim.garble(1.5)
        assert wait_for(lambda: sensor.status == "bad data"), sensor.status
        assert wait_for(lambda: sensor.status == "connected", timeout=5)
        sim.stall(1.5)
        assert wait_for(lambda: sensor.status == "no data"), sensor.status
        assert wait_for(lambda: sensor.status == "connected", timeout=5)


def test_a_port_that_is_not_there_says_disconnected_and_keeps_trying(tmp_path):
    with Sensor(str(tmp_path / "ttyNothing")) as sensor:
        assert wait_for(lambda: sensor.status == "disconnected")
        assert "ttyNothing" in sensor.detail


def test_wrong_chip_and_calibration_files(tmp_path):
    with Bno055Simulator() as sim, serial.Serial(sim.port, 115200, timeout=0.2) as line:
        chip = Bno055Uart(line)
        assert chip.begin() == 0xA0
        chip.save_offsets(tmp_path / "calibration.json")
        sim.registers[0x55:0x6B] = bytes(22)
        chip.load_offsets(tmp_path / "calibration.json")
        assert bytes(sim.registers[0x55:0x6B]) == bytes(range(1, 23))  # restored, written in CONFIG mode
        (tmp_path / "bad.json").write_text("{}")
        with pytest.raises(SensorError, match="bad.json"):
            chip.load_offsets(tmp_path / "bad.json")
        sim.registers[0] = 0x00
        with pytest.raises(SensorError, match="CHIP_ID is 0x00"):
            chip.begin()


def test_text_line_parser():
    q, cal = parse_text_line("X: 90.0000\tY: 0.0000\tZ: 0.0000\t\tSys:3 G:3 A:2 M:1")
    np.testing.assert_allclose(q, euler_to_quat(90, 0, 0), atol=1e-9)
    assert cal == (3, 3, 2, 1)
    q, cal = parse_text_line("Quaternion: 0.7071, 0.0000, 0.0000, 0.7071")
    np.testing.assert_allclose(q, [0.70710678, 0, 0, 0.70710678], atol=1e-4)
    assert parse_text_line("Orientation: 10 20 30")[0] is not None
    assert parse_text_line("Calibration: 1 2 3 0") == (None, (1, 2, 3, 0))
    for nonsense in ("", "Orientation Sensor Test", "X: nan Y: 1 Z: 2", "Quaternion: 0, 0, 0, 0", "\x00\xff garbage"):
        assert parse_text_line(nonsense)[0] is None
    assert quat_to_heading_roll_pitch(euler_to_quat(30, 10, -20)) == pytest.approx((30, 10, -20))


def pointing(heading_deg, elevation_deg):
    """A sensor orientation whose +X points at this azimuth (clockwise, toward the dancer's right) and
    elevation: turned about its Z (up) axis, then tilted up about its Y axis."""
    turn = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), -np.radians(heading_deg))
    tilt = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), -np.radians(elevation_deg))
    return quat_mul(turn, tilt)


def test_the_mapping_puts_a_known_orientation_on_the_expected_ring_and_filter():
    bank = wb.BankConfig()
    mapping = SensorMapping(bank)
    filters = wb.ModalBank(bank).positions()
    aim = mapping.aim(pointing(0, 0))  # forward, level: the filter straight ahead on the middle ring
    assert (aim.ring, aim.filter % bank.per_ring) == (4, 0)
    aim = mapping.aim(pointing(72, 0))  # a fifth of a turn to the right: the third filter of the ring
    assert (aim.ring, aim.filter) == (4, 4 * bank.per_ring + 2)
    np.testing.assert_allclose(aim.target, filters[aim.filter])
    assert filters[aim.filter][2] > 0  # on the dancer's right
    aim = mapping.aim(pointing(180, 90))  # straight up: the top ring
    assert aim.ring == bank.rings - 1 and aim.elevation == pytest.approx(90)
    aim = mapping.aim(pointing(0, -90))
    assert aim.ring == 0
    worn = euler_to_quat(123.0, 17.0, -40.0)  # set zero: whatever the wearer's orientation now, it is forward
    mapping.set_zero(worn)
    aim = mapping.aim(worn)
    assert aim.azimuth == pytest.approx(0, abs=1e-6) and aim.elevation == pytest.approx(0, abs=1e-6)
    continuous = SensorMapping(bank, discrete=False).aim(pointing(50, 10))
    assert np.hypot(continuous.target[0], continuous.target[2]) == pytest.approx(bank.radius_cm)
    assert continuous.azimuth == pytest.approx(50)


def test_the_pointing_direction_is_the_reading_turned_out_of_zero_into_world_axes():
    """`direction` works with a matrix made at set zero; it must equal the quaternions' own chain."""
    from workbench.core.instrument.sensor_mapping import SENSOR_TO_WORLD
    from workbench.core.quat import quat_conj, quat_rotate

    rng = np.random.default_rng(7)
    mapping = SensorMapping()
    for _ in range(3):
        zero = rng.normal(size=4)
        mapping.set_zero(zero)
        zero = zero / np.linalg.norm(zero)
        for q in rng.normal(size=(50, 4)):
            relative = quat_mul(quat_conj(zero), q / np.linalg.norm(q))
            world = quat_mul(quat_mul(SENSOR_TO_WORLD, relative), quat_conj(SENSOR_TO_WORLD))
            np.testing.assert_allclose(mapping.direction(q), quat_rotate(world, np.array([1.0, 0.0, 0.0])), atol=1e-12)


def test_the_sensor_drives_the_hand_target_and_release_on_loss(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))
    expected = SensorMapping().aim(pointing(72, 0))
    with Bno055Simulator(lambda t: pointing(72, 0)) as sim, Sensor(sim.port, protocol="uart") as sensor:
        driver = SensorDriver(sensor, engine, joint="right_hand", on_loss="release").start()
        assert wait_for(lambda: engine.controls.reaches != ())
        (reach,) = engine.controls.reaches
        assert reach.name == "right_hand" and tuple(reach.target) == expected.target
        sim.disappear()
        assert wait_for(lambda: engine.controls.reaches == ()), "released when the sensor was lost"
        sim.reappear()
        assert wait_for(lambda: engine.controls.reaches != (), timeout=8), "and taken again when it returns"
        driver.stop()
        assert engine.controls.reaches == ()


def test_offline_the_sensor_path_moves_the_hand_toward_the_selected_filters(tmp_path, monkeypatch):
    """Like `puppeteer perform`: the wearer points at four filters in turn, two seconds each."""
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    model, motion = wb.load_model(), wb.load_motion("deepmimic:dance_b")
    mapping = SensorMapping()
    hand = motion.skeleton.index("right_hand")
    controlled, plain = wb.Engine(model, motion), wb.Engine(model, motion)
    closer = []
    for heading, elevation in [(90, 0), (45, 20), (135, -20), (90, 40)]:
        aim = mapping.aim(pointing(heading, elevation))
        controlled.set_reach("right_hand", aim.target, png=20, sca=1.0)
        with_control = controlled.render(100).positions[:, hand]
        without = plain.render(100).positions[:, hand]
        target = np.asarray(aim.target)
        closer.append(np.linalg.norm(without - target, axis=1).mean() - np.linalg.norm(with_control - target, axis=1).mean())
    assert np.mean(closer) > 15.0 and min(closer) > 5.0, closer  # measured: 20 to 33 cm closer


def test_the_sensor_takes_hold_by_the_grip_as_the_page_does(tmp_path, monkeypatch):
    """The sensor's target is reached by the same reach as a drag's: the live dancer's hand, steered by a
    simulated BNO055, gets as near a filter as its recorded reach allows (within 10 cm of where the
    recording's hand came nearest), where the paper's method ends it far off."""
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    model, motion = wb.load_model(), wb.load_motion("deepmimic:dance_a")
    hand = motion.skeleton.index("right_hand")
    engine = wb.Engine(model, motion)
    seen = []
    engine.add_listener(lambda index, rotations, positions: seen.append(positions[hand].copy()))
    with Bno055Simulator(lambda t: pointing(80, 10)) as sim, Sensor(sim.port, protocol="uart") as sensor:
        driver = SensorDriver(sensor, engine, joint="right_hand").start()
        assert wait_for(lambda: engine.controls.reaches != ())
        engine.start()
        time.sleep(3.0)
        engine.stop()
        (reach,) = engine.controls.reaches
        driver.stop()
    assert reach.method == "grip"
    target = np.asarray(reach.target)
    live = np.median(np.linalg.norm(np.array(seen[-100:]) - target, axis=1))
    paper = wb.Engine(model, motion)
    paper.set_reach("right_hand", target, method="paper")
    papers = np.median(np.linalg.norm(paper.render(150).positions[50:, hand] - target, axis=1))
    nearest = np.linalg.norm(motion.positions()[:, hand] - target, axis=1).min()
    assert live <= nearest + 10 and live < papers - 10, (live, papers, nearest)


def test_the_sensor_command_checks_the_wiring(capsys):
    with Bno055Simulator() as sim:
        assert main(["sensor", "--port", sim.port, "--seconds", "1.5"]) == 0
    out = capsys.readouterr().out
    assert "chip id 0xA0" in out and "status: connected" in out and "filter" in out
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("summary:") and " Hz" in summary
    rate = float(summary.split("(")[1].split(" Hz")[0])
    assert rate > 30


def test_the_sensor_command_on_a_missing_port_exits_nonzero(tmp_path, capsys):
    assert main(["sensor", "--port", str(tmp_path / "nothing"), "--seconds", "0.5"]) == 1
    assert "disconnected" in capsys.readouterr().out


def test_what_fails_on_the_sensors_thread_reaches_the_pages_problem_line(tmp_path, monkeypatch):
    """A listener that raises and a reach the engine refuses are both in ``engine.problems`` (which the page's
    problem line shows), not in a string the next reading overwrites; the readings go on."""
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))
    engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))

    def broken(reading):
        raise RuntimeError("a view that broke")

    with Bno055Simulator(lambda t: pointing(72, 0)) as sim, Sensor(sim.port, protocol="uart", problems=engine.problems) as sensor:
        sensor.add_listener(broken)
        monkeypatch.setattr(engine, "set_reach", lambda *a, **k: (_ for _ in ()).throw(wb.ControlError("the reach was refused")))
        driver = SensorDriver(sensor, engine, joint="right_hand").start()
        assert wait_for(lambda: len(engine.problems.latest()) == 2)
        seen = sensor.readings
        assert wait_for(lambda: sensor.readings > seen + 10)  # the sensor reads on
        driver.stop()
    problems = {p.where.rpartition(".")[2]: p.message for p in engine.problems.latest()}  # a listener's place is its name
    assert "a view that broke" in problems["broken"], problems
    assert problems["the sensor's steering"] == "ControlError: the reach was refused", problems
