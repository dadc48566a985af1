"""The widget components headless: each is a view over one piece of engine or instrument state — it
sets that state when moved and shows it when it was set elsewhere. (The browser tests drive the same
components in a real page.)"""

import asyncio
import threading
import time

import numpy as np
import pytest

import workbench as wb
from workbench.core.quat import quat_rotate
from workbench.widgets import (
    BrowserSound,
    DancerView,
    EulerSliders,
    InstrumentControls,
    IterationControls,
    JointSelector,
    PlayheadControls,
    ReachControls,
    SensorPanel,
    Workbench,
)
from workbench.widgets.common import Echo, KernelThread
from workbench.widgets.problem_line import ProblemLine


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def engine(model, dance_a):
    return wb.Engine(model, dance_a)


def unpack(data: bytes, n_points: int, n_filters: int, ghost: bool, targets: int):
    """Read one frame the way js/view.js does."""
    a = np.frombuffer(data, np.float32)
    header, at = a[:8], 8
    assert list(header[1:5]) == [n_points, ghost, targets, n_filters]

    def take(n):
        nonlocal at
        at += n
        return a[at - n : at]

    out = {"index": header[0], "held": int(header[6]), "trail": int(header[7]), "dancer": take(3 * n_points).reshape(-1, 3)}
    out["ghost"] = take(3 * n_points).reshape(-1, 3) if ghost else None
    out["box"], out["targets"], out["levels"] = take(8), take(4 * targets).reshape(-1, 4), take(n_filters)
    out["strikes"] = take(2 * int(header[5])).reshape(-1, 2).astype(int)
    assert at == len(a)
    return out


def test_the_view_packs_pose_box_targets_and_lit_filters(engine, dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    view = DancerView(engine, instrument)
    engine.set_orientation("right_shoulder", euler=(0, 0, -120))
    engine.set_reach("right_hand", (40, 10, 50))
    frames = engine.step()
    positions = frames.positions[0].copy()
    hand = dance_a.skeleton.index("right_hand")
    near = int(np.argmin(np.linalg.norm(instrument.bank.positions() - positions[hand], axis=1)))
    positions[hand] = instrument.bank.positions()[near]  # the hand right on a filter lights it fully
    f = unpack(view.pack(7, frames.rotations[0], positions), len(positions), instrument.bank.n_filters, True, 1)
    assert f["index"] == 7
    np.testing.assert_allclose(f["dancer"], positions, atol=1e-4)
    np.testing.assert_allclose(f["targets"][0], (hand, 40, 10, 50))
    assert f["levels"][near] == pytest.approx(1.0) and f["levels"].max() <= 1.0
    assert [near, hand] in f["strikes"].tolist()  # which joint struck it
    np.testing.assert_allclose(f["ghost"], dance_a.positions()[engine.playhead_frame], atol=1e-4)
    # the box lies along the held joint's bone: its +X turned by its rotation points shoulder → elbow
    shoulder, elbow = dance_a.skeleton.index("right_shoulder"), dance_a.skeleton.index("right_elbow")
    assert (f["held"], f["trail"]) == (shoulder, elbow)  # the trail follows the held bone's end
    bone = positions[elbow] - positions[shoulder]
    along = quat_rotate(f["box"][3:7].astype(float), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(along, bone / np.linalg.norm(bone), atol=1e-4)
    assert f["box"][7] == pytest.approx(np.linalg.norm(bone), rel=1e-4)
    engine.clear_orientation()
    f = unpack(view.pack(8, frames.rotations[0], positions), len(positions), 100, True, 1)
    assert np.isnan(f["box"]).all() and (f["held"], f["trail"]) == (-1, hand)  # now the reaching hand's trail


def test_a_struck_filter_lights_with_the_strike_and_fades_over_its_t60(engine, dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    view = DancerView(engine, instrument, ghost=False)
    rotations, positions = engine.motion.rotations[0], dance_a.positions()[0].copy()
    foot, filters = dance_a.skeleton.index("left_foot"), instrument.bank.positions()
    for p in instrument.points:
        positions[p] = (0.0, 200.0, 0.0)  # far from every filter

    def frame():
        return unpack(view.pack(0, rotations, positions), len(positions), len(filters), False, 0)

    assert frame()["levels"].max() == 0
    radius = instrument.exciter.config.radius_cm
    positions[foot] = filters[42] + (0.0, 0.0, radius / 2)  # half the strike radius away: half strength
    struck = frame()
    assert struck["levels"][42] == pytest.approx(0.5, abs=1e-6) and [42, foot] in struck["strikes"].tolist()
    assert set(struck["strikes"][:, 1]) == {foot}  # the foot struck it (and its neighbours in the rings above and below)
    staying = frame()  # still near: no new strike, the light fades as the filter rings
    assert staying["strikes"].size == 0 and staying["levels"][42] == pytest.approx(0.5 - 0.5 / (1.5 * 50))
    instrument.set_parameter("t60", 0.5)  # a shorter ring fades faster
    assert frame()["levels"][42] == pytest.approx(0.5 - 0.5 / (1.5 * 50) - 0.5 / (0.5 * 50))
    for _ in range(25):
        f = frame()
    assert f["levels"].max() == 0


def test_dragging_the_red_ball_moves_the_reach_and_the_panel_shows_it(engine, dance_a):
    view, panel = DancerView(engine), ReachControls(engine, joint="left_hand")
    hand = dance_a.skeleton.index("left_hand")
    engine.set_reach("left_hand", (30, 40, -40), png=10, sca=0.5)
    view._on_msg(view, {"kind": "reach", "point": hand, "target": [35.0, 45.0, -20.0]}, [])
    (r,) = engine.controls.reaches
    assert tuple(r.target) == (35, 45, -20) and (r.png, r.sca) == (10, 0.5)  # png and sca as they were
    assert (panel.pad.x, panel.pad.y, panel.z.value) == (35, 45, -20)
    view.move_target(dance_a.skeleton.index("right_hand"), (0, 0, 0))  # a ball let go meanwhile: nothing
    assert [r.name for r in engine.controls.reaches] == ["left_hand"]


def test_dragging_the_ring_points_the_held_bone_where_it_was_dragged(engine, dance_a):
    view, sliders = DancerView(engine), EulerSliders(engine)
    skeleton = dance_a.skeleton
    shoulder, elbow = skeleton.index("right_shoulder"), skeleton.index("right_elbow")
    engine.set_orientation("right_shoulder", euler=(10, 20, 30))
    frames = engine.step()
    view.on_frame(0, frames.rotations[-1], frames.positions[-1])
    aim = np.array([0.2, 0.9, -0.3]) / np.linalg.norm([0.2, 0.9, -0.3])
    view._on_msg(view, {"kind": "turn", "joint": shoulder, "direction": aim.tolist()}, [])
    rotations = frames.rotations[-1].copy()
    rotations[shoulder] = engine.controls.orientation.quat  # the held local orientation, in today's parents
    points = wb.forward_kinematics(rotations, skeleton.offsets, skeleton.parents)
    bone = points[elbow] - points[shoulder]
    np.testing.assert_allclose(bone / np.linalg.norm(bone), aim, atol=1e-6)
    assert [s.value for s in sliders.sliders] != [10, 20, 30]  # the sliders show the turned orientation
    view.turn(elbow, aim)  # not the held joint (a stale message): nothing
    assert engine.controls.orientation.joint == shoulder


def test_clicking_a_joint_makes_it_the_controlled_one(engine, dance_a):
    view, reach, sliders = DancerView(engine), ReachControls(engine), EulerSliders(engine)
    skeleton = dance_a.skeleton
    frames = engine.step()
    view.on_frame(0, frames.rotations[-1], frames.positions[-1])
    right, left = skeleton.index("right_hand"), skeleton.index("left_hand")
    view.select(right)  # nothing held: the hand reaches for where it is, a ball to drag
    (r,) = engine.controls.reaches
    assert r.point == right and np.allclose(r.target, frames.positions[-1][right]) and reach.joint.value == "right_hand"
    view.select(left)  # the reach moves to the left hand, its target kept
    (r2,) = engine.controls.reaches
    assert r2.point == left and np.allclose(r2.target, r.target) and reach.joint.value == "left_hand"
    engine.set_orientation("right_shoulder", euler=(0, 0, -90))
    view._on_msg(view, {"kind": "select", "point": left}, [])  # a hand is a site: the joint it turns with is held
    o = engine.controls.orientation
    assert o.joint == skeleton.index("left_elbow") and sliders.joint.value == "left_elbow"
    np.testing.assert_allclose(o.quat, frames.rotations[-1][o.joint], atol=1e-6)  # from where it is: nothing jumps


def test_a_refused_drag_is_said_in_the_view(engine, dance_a):
    view = DancerView(engine)
    said = []
    view.send = lambda content, buffers=None: said.append(content)
    engine.set_reach("left_hand", (30, 40, -40))
    view._on_msg(view, {"kind": "reach", "point": dance_a.skeleton.index("left_hand"), "target": [float("nan"), 0, 0]}, [])
    assert said and said[0]["kind"] == "note" and "target" in said[0]["text"]
    view._on_msg(view, {"kind": "unknown"}, [])  # not ours: ignored
    assert len(said) == 1


def test_the_body_is_thick_where_a_body_is_and_the_head_largest(dance_a, cmu_dir):
    from workbench.widgets.view import body_shape

    for skeleton in (dance_a.skeleton, wb.load_motion(cmu_dir / "01_01.bvh").skeleton):
        radii, (head, a, b, t) = body_shape(skeleton, 170.0)
        index = skeleton.index
        assert head == index("head") and radii[head] == max(radii) and 0 < t <= 1
        assert radii[index("spine")] > radii[index("right_knee")] > radii[index("right_elbow")] > radii[index("right_hand")] > 0
        inside = [i for i, p in enumerate(skeleton.parents) if p == head]
        assert all(radii[i] == 0 for i in inside) and sum(r == 0 for r in radii) == len(inside)


def test_the_view_sends_frames_in_chunks_on_the_engine_clock(engine):
    view = DancerView(engine, ghost=False, chunk_frames=4)
    sent = []
    view.observe(lambda change: sent.append(change["new"]), "frames")
    for k, (rot, pos) in enumerate(zip(engine.motion.rotations[:8], engine.motion.positions()[:8])):
        view.on_frame(k, rot, pos)
    assert len(sent) == 2
    size = len(sent[0]) // 4
    assert [
        np.frombuffer(chunk, np.float32)[0] for chunk in sent for chunk in [chunk[i * size : (i + 1) * size] for i in range(4)]
    ] == list(range(8))
    view.close()
    assert view.on_frame not in engine.listeners


class RecordingSound(BrowserSound):
    """BrowserSound with its messages kept instead of sent to a front end (no kernel in this test)."""

    def send(self, content, buffers=None):
        self.messages = getattr(self, "messages", []) + [(content, buffers)]


def test_browser_sound_streams_the_instrument_in_numbered_int16_chunks(engine, dance_a):
    sound = RecordingSound(engine, wb.Instrument(dance_a.skeleton), chunk_frames=4)
    positions = dance_a.positions()
    for k in range(8):
        sound.on_frame(k, None, positions[k])
    assert not hasattr(sound, "messages"), "nothing is rendered or sent before a page presses Start"
    sound.listeners = 1
    for k in range(8):
        sound.on_frame(k, None, positions[k])
    assert [m[0]["seq"] for m in sound.messages] == [0, 1]
    pcm = np.concatenate([np.frombuffer(b[0], np.int16) for _, b in sound.messages]).reshape(-1, 2)
    expected = wb.Instrument(dance_a.skeleton).render(positions[:8])
    assert pcm.shape == expected.shape == (8 * 960, 2)
    np.testing.assert_allclose(pcm / 32767, expected, atol=1 / 32767)


def test_joint_selector_offers_common_names_first(dance_a):
    choose = JointSelector(dance_a.skeleton, "right_hand")
    values = [v for _, v in choose.options]
    assert values[: len(dance_a.skeleton.aliases)] == list(dance_a.skeleton.aliases) and choose.value == "right_hand"
    joints = [v for _, v in JointSelector(dance_a.skeleton, joints_only=True).options]
    assert "right_hand" not in joints and "right_wrist" not in joints  # a fixed site cannot be oriented


def test_euler_sliders_hold_the_joint_and_show_what_was_set_elsewhere(engine):
    sliders = EulerSliders(engine)
    sliders.sliders[2].value = -120
    assert engine.controls.orientation is None  # not before the control is switched on
    sliders.active.value = True
    np.testing.assert_allclose(engine.controls.orientation.quat, wb.quat.quat_from_euler((0, 0, -120), "XYZ"), atol=1e-9)
    engine.set_orientation("left_shoulder", euler=(10, 20, 30))  # e.g. from OSC
    assert sliders.joint.value == "left_shoulder" and [s.value for s in sliders.sliders] == [10, 20, 30]
    sliders.reset.click()
    np.testing.assert_allclose(engine.controls.orientation.quat, [1, 0, 0, 0], atol=1e-9)
    sliders.active.value = False
    assert engine.controls.orientation is None


def test_int_never_passes_enc(engine):
    iterations = IterationControls(engine)
    iterations.enc.value = 8
    iterations.int.value = 6
    assert (engine.controls.enc, engine.controls.int) == (8, 6)
    iterations.enc.value = 3
    assert iterations.int.value == 3 and (engine.controls.enc, engine.controls.int) == (3, 3)
    engine.set_iterations(enc=10, int=2)
    assert (iterations.enc.value, iterations.int.value, iterations.int.max) == (10, 2, 10)


def test_raising_enc_gives_back_the_int_that_lowering_it_cut(engine):
    iterations = IterationControls(engine)
    iterations.enc.value, iterations.int.value = 8, 6
    iterations.enc.value = 3
    assert (engine.controls.enc, engine.controls.int) == (3, 3)
    iterations.enc.value = 8
    assert iterations.int.value == 6 and (engine.controls.enc, engine.controls.int) == (8, 6)
    engine.set_iterations(enc=10, int=2)  # chosen elsewhere (OSC, a session): that is the int to give back now
    iterations.enc.value = 1
    iterations.enc.value = 10
    assert (iterations.int.value, engine.controls.int) == (2, 2)


def test_the_reach_panel_says_how_the_joint_reaches_and_sets_it(engine):
    from workbench.core.engine.controls import DEFAULT_PNG

    reach = ReachControls(engine, joint="left_hand")
    assert reach.method.value == "grip" and reach.png.value == DEFAULT_PNG["grip"]
    assert "take hold" in reach.method.tooltips[0] or "takes hold" in reach.method.tooltips[0]
    assert "the paper" in reach.method.tooltips[1]
    reach.active.value = True
    assert engine.controls.reaches[0].method == "grip" and "paper" not in reach.reaching.value
    target = tuple(engine.controls.reaches[0].target)
    reach.method.value = "paper"
    (r,) = engine.controls.reaches
    assert r.method == "paper" and tuple(r.target) == target and "the paper's method" in reach.reaching.value
    engine.set_reach("left_hand", method="grip")  # e.g. from OSC's /workbench/reach/method
    assert reach.method.value == "grip"


def test_reach_controls_set_the_target_and_show_the_reachable_range(engine, dance_a):
    reach = ReachControls(engine, joint="left_hand")
    hand = dance_a.positions()[:, dance_a.skeleton.index("left_hand")]
    cloud = np.asarray(reach.pad.cloud).reshape(-1, 2)
    assert cloud[:, 0].min() == pytest.approx(hand[:, 0].min(), abs=0.1) and cloud[:, 1].max() == pytest.approx(
        hand[:, 1].max(), abs=0.1
    )
    reach.active.value = True
    reach.pad.x, reach.pad.y, reach.z.value, reach.png.value = 30, 40, -40, 10
    (r,) = engine.controls.reaches
    assert r.name == "left_hand" and tuple(r.target) == (30, 40, -40) and r.png == 10
    reach.png.value = 10_000  # the slider stops at the recording's windows (74 in dance_a)
    assert engine.controls.reaches[0].png == reach.png.max == dance_a.n_frames - 7 == 74
    engine.set_reach("left_hand", (5, 6, 7), png=3)  # e.g. from OSC
    assert (reach.pad.x, reach.pad.y, reach.z.value, reach.png.value) == (5, 6, 7, 3)
    reach.joint.value = "right_hand"  # the panel moves to another joint: the left hand is let go
    assert [r.name for r in engine.controls.reaches] == ["right_hand"]
    reach.active.value = False
    assert engine.controls.reaches == ()


def test_playhead_controls_refuse_a_range_shorter_than_a_window_and_switch_clips(engine):
    playhead = PlayheadControls(engine)
    playhead.range.value = (10, 60)
    assert (engine.controls.playhead.start, engine.controls.playhead.stop) == (10, 60)
    playhead.range.value = (10, 12)
    assert "playhead stop" in playhead.status.value and engine.controls.playhead.stop == 60
    playhead.clip.value = "deepmimic:dance_b"
    assert engine.motion.source == "deepmimic:dance_b" and playhead.range.value == (0, engine.motion.n_frames)
    playhead.increment.value = 0
    assert engine.controls.playhead.increment == 0


def test_a_sliders_page_snapping_a_value_shown_there_is_not_taken_for_a_move(engine, dance_a, monkeypatch):
    """ipywidgets' slider views send back the value the kernel set, snapped to the slider's step, a few ms
    later (float noise too, on a value already on it). Taken for a person's move, it set a camera's,
    sensor's or MIDI's newer value back to a rounded copy of an older one. Here the page's snap is set as
    the comm sets it, outside the panel's own showing; a person's move is a step or more."""
    reach = ReachControls(engine, joint="left_hand")
    engine.set_reach("left_hand", (30.0, 40.0, -12.37))  # a camera's target
    engine.set_reach("left_hand", (30.0, 40.0, -14.81))  # and its next, before the page's snap of the first came back
    assert reach.z.value == pytest.approx(-14.81)
    reach.z.value = -12.0  # the page's snap of the first
    reach.z.value = -15.0  # and of the second
    assert engine.controls.reaches[0].target[2] == pytest.approx(-14.81)
    reach.z.value = -13.0  # a person, a step on
    assert engine.controls.reaches[0].target[2] == -13.0
    monkeypatch.setattr(Echo, "KEPT_S", 0.0)  # a moment later
    reach.z.value = -12.0  # back to where the camera had it: a person's move now
    assert engine.controls.reaches[0].target[2] == -12.0
    monkeypatch.undo()

    sliders = EulerSliders(engine)
    engine.set_orientation("right_shoulder", euler=(10.3, 0.0, -120.2))  # a sensor's
    quat, shown = engine.controls.orientation.quat.copy(), sliders.sliders[0].value
    sliders.sliders[0].value = shown + 1e-12  # the page's float noise on a whole degree
    assert np.array_equal(engine.controls.orientation.quat, quat)
    sliders.sliders[0].value = shown + 5.0
    assert not np.array_equal(engine.controls.orientation.quat, quat)

    instrument = wb.Instrument(dance_a.skeleton)
    controls = InstrumentControls(instrument)
    slider = controls.sliders["t60"]  # logarithmic: snapped in the exponent
    instrument.set_parameter("t60", 2.345)  # a MIDI knob's
    exponent = slider.min + round((np.log10(2.345) - slider.min) / slider.step) * slider.step
    slider.value = 10**exponent
    assert instrument.parameter("t60") == pytest.approx(2.345)
    slider.value = 4.0
    assert instrument.parameter("t60") == pytest.approx(4.0)


def test_instrument_controls_play_the_parameter_table(dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    controls = InstrumentControls(instrument)
    controls.sliders["t60"].value = 3.0
    controls.sliders["coupling_horizontal"].value = 0.1
    assert instrument.bank.config.t60 == pytest.approx(3.0) and instrument.bank.config.coupling_horizontal == pytest.approx(0.1)
    controls.kind.value = "noise"
    assert instrument.exciter.config.kind == "noise"
    controls.joints.value = ("head",)
    assert instrument.points == [dance_a.skeleton.index("head")]


def test_the_joints_that_play_are_tick_boxes_in_plain_words(dance_a, cmu_dir):
    for motion in (dance_a, wb.load_motion(cmu_dir / "01_01.bvh")):
        instrument = wb.Instrument(motion.skeleton)
        controls = InstrumentControls(instrument)
        labels = [box.description for box in controls.joints.children]
        assert "right hand" in labels and "left foot" in labels and not any("_" in label for label in labels), labels
        ticked = {box.description for box in controls.joints.children if box.value}
        assert ticked == {"right hand", "left hand", "right foot", "left foot"}  # what plays, seen without scrolling
        assert all(box.tooltip for box in controls.joints.children)
        controls.joints.boxes["head"].value = True
        assert "head" in controls.joints.value and motion.skeleton.index("head") in instrument.points


def test_the_workbench_runs_one_clock_for_view_and_sound_and_stops_it():
    bench = Workbench()
    try:
        assert bench.engine.running and bench.playhead.play.value
        assert bench.view.on_frame in bench.engine.listeners and bench.sound.on_frame in bench.engine.listeners
        bench.playhead.play.value = False
        assert not bench.engine.running
    finally:
        bench.close()
    assert not bench.engine.running


def wait_for(condition, timeout=5.0):
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.02)
    return condition()


def test_sensor_panel_connects_to_the_simulator_and_drives_the_target(engine):
    pytest.importorskip("serial")
    panel = SensorPanel(engine)
    assert panel.port.value == "simulator (no hardware)"
    panel.drives.value = True
    panel.connect.value = True
    try:
        assert wait_for(lambda: panel.sensor.status == "connected" and engine.controls.reaches != ()), panel.status.value
        panel.refresh()
        assert "connected" in panel.state.value and "filter" in panel.orientation.value
        assert all(0 <= bar.value <= 3 for bar in panel.calibration)
        (reach,) = engine.controls.reaches
        assert reach.name == "right_hand" and tuple(reach.target) == panel.driver.aim.target
        panel.drives.value = False
        assert engine.controls.reaches == ()
    finally:
        panel.connect.value = False
    assert panel.sensor is None and panel.state.value == "not connected"


def test_the_problem_line_says_what_failed_and_clears_when_it_stops(engine):
    line = ProblemLine(engine, recent=0.5)
    try:
        engine.problems.report("the sound", ValueError("bad block"))
        line.refresh()
        assert "the sound failed" in line.value and "bad block" in line.value and "undo" in line.value
        time.sleep(0.6)
        line.refresh()
        assert line.value == ""
    finally:
        line.close()


def test_joint_lists_name_each_joint_once_in_plain_words(dance_a):
    labels = [label for label, _ in JointSelector(dance_a.skeleton).options]
    assert len(labels) == len(dance_a.skeleton.names) == len(set(labels))
    assert "right hand (right_wrist)" in labels and "right shoulder" in labels
    assert not any(label.endswith("(right_shoulder)") for label in labels)


def test_the_position_panel_shows_reaches_set_elsewhere(engine):
    panel = ReachControls(engine, joint="right_hand")
    engine.set_reach("left_hand", (30, 40, -40), png=10, sca=0.5)  # the quickstart's call, from code
    assert panel.joint.value == "left_hand" and panel.active.value
    assert (panel.pad.x, panel.pad.y, panel.z.value, panel.png.value, panel.sca.value) == (30, 40, -40, 10, 0.5)
    assert "left hand" in panel.reaching.value
    panel.active.value = False  # the panel lets go of the joint it shows
    assert engine.controls.reaches == ()
    assert "none" in panel.reaching.value


def test_the_instrument_panel_follows_changes_made_elsewhere_and_resets(dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    controls = InstrumentControls(instrument)
    worker = threading.Thread(
        target=lambda: (instrument.set_parameter("t60", 4.0), instrument.set_kind("noise"), instrument.set_joints(["head"]))
    )
    worker.start()
    worker.join()
    assert controls.sliders["t60"].value == pytest.approx(4.0, rel=0.03) and controls.kind.value == "noise"
    assert controls.joints.value == ("head",)
    controls.joints.value = ()
    assert instrument.points == [] and "only ring out" in controls.note.value
    controls.reset.click()
    assert instrument.bank.config.t60 == pytest.approx(1.5) and instrument.exciter.config.kind == "impulse"
    assert controls.sliders["t60"].value == pytest.approx(1.5, rel=0.03) and len(controls.joints.value) == 4


def test_calls_from_other_threads_run_on_the_kernels_thread_newest_only():
    async def kernel():
        here = KernelThread()
        ran = []
        worker = threading.Thread(
            target=lambda: [here.call_latest("show", lambda v: ran.append((v, threading.get_ident())), v) for v in range(100)]
        )
        worker.start()
        worker.join()
        for _ in range(5):
            await asyncio.sleep(0.01)
        return ran

    ran = asyncio.run(kernel())
    assert ran[-1][0] == 99 and len(ran) < 100  # the newest value shown; the ones it replaced were skipped
    assert {thread for _, thread in ran} == {threading.get_ident()}  # all on the loop's thread


def test_a_sensor_at_100_hz_and_a_drag_lose_nothing_and_widgets_change_only_on_the_kernels_thread(engine):
    """The sensor's thread moves the target 100 times a second while a person drags sca in the panel on
    the kernel's thread: the engine ends with both, the panel shows both, and no widget was set elsewhere."""
    import traitlets

    engine.index_for("right_hand")

    async def kernel():
        panel = ReachControls(engine, joint="right_hand")
        setters = set()
        for w in (panel.active, panel.joint, panel.pad, panel.z, panel.png, panel.sca, panel.reaching, panel.status):
            w.observe(lambda change: setters.add(threading.get_ident()), names=traitlets.All)
        stop, targets = threading.Event(), []

        def sensor():
            for k in range(1000):
                if stop.is_set():
                    break
                targets.append((30.0 + k % 50, 40.0, 10.0))
                engine.set_reach("right_hand", targets[-1])  # what SensorDriver.on_reading does
                time.sleep(0.01)

        worker = threading.Thread(target=sensor)
        worker.start()
        await asyncio.sleep(0.2)
        for sca in np.linspace(1.0, 0.3, 15):  # a drag: the slider's value changes on the kernel's thread
            panel.sca.value = float(round(sca, 2))
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.2)
        stop.set()
        worker.join()
        await asyncio.sleep(0.05)  # the last change reaches the panel
        return panel, setters, targets

    panel, setters, targets = asyncio.run(kernel())
    (reach,) = engine.controls.reaches
    assert reach.sca == pytest.approx(0.3) and tuple(reach.target) == targets[-1]  # neither was lost
    assert panel.sca.value == pytest.approx(0.3) and (panel.pad.x, panel.pad.y, panel.z.value) == targets[-1]
    assert setters == {threading.get_ident()}  # every widget change on the kernel's (the loop's) thread


def test_a_widgets_echo_lasts_until_its_outermost_setting_ends():
    from workbench.widgets.common import Echo

    echo = Echo()
    assert not echo
    with echo:
        with echo:  # e.g. a panel turning to another joint while it shows the engine's controls
            assert echo
        assert echo  # the outer setting is still under way: what the observers see is still an echo
    assert not echo


#: the only synced state that changes on the engine's clock thread (docs/design.md, Threads: the exception)
CLOCK_THREAD_STATE = {("DancerView", "frames"), ("DancerView", "region"), ("BrowserSound", "a sound chunk")}


def test_only_the_views_frames_and_region_and_the_sounds_chunks_leave_on_the_clocks_thread(model, dance_a, monkeypatch):
    """The whole page live for 1.5 s with a reach set and the sound playing: every other widget changes on
    the kernel's thread, and these three never do there (so no trait is written by two threads)."""
    import ipywidgets

    changes = []
    notify, send = ipywidgets.Widget.notify_change, ipywidgets.Widget.send

    def recorded_notify(widget, change):
        if change["name"] in widget.keys and not change["name"].startswith("_"):
            changes.append((threading.current_thread() is threading.main_thread(), type(widget).__name__, change["name"]))
        return notify(widget, change)

    def recorded_send(widget, content, buffers=None):
        changes.append((threading.current_thread() is threading.main_thread(), type(widget).__name__, "a sound chunk"))
        return send(widget, content, buffers)

    async def kernel():
        bench = Workbench(dance_a, model, start=False)
        monkeypatch.setattr(ipywidgets.Widget, "notify_change", recorded_notify)
        monkeypatch.setattr(BrowserSound, "send", recorded_send)
        bench.sound.listeners = 1  # a page plays the sound
        bench.engine.set_reach("right_hand", (30.0, 40.0, 20.0))
        bench.engine.start()
        try:
            await asyncio.sleep(1.5)
        finally:
            bench.engine.stop()
        await asyncio.sleep(0.1)
        bench.close()

    asyncio.run(kernel())
    elsewhere = {(kind, name) for on_kernel, kind, name in changes if not on_kernel}
    on_kernel = {(kind, name) for on_kernel, kind, name in changes if on_kernel}
    assert elsewhere == CLOCK_THREAD_STATE, elsewhere
    assert not on_kernel & CLOCK_THREAD_STATE, on_kernel & CLOCK_THREAD_STATE
    assert len(on_kernel) > 3, on_kernel  # the panels did show the reach, there


@pytest.mark.slow
def test_play_lets_the_old_engine_and_its_widgets_go(model, dance_a):
    """`Workbench.play` ten times over, live: every engine it replaced is collected (the live clock gives back
    what it froze, the views hold nothing through anywidget's file watch), and no widget is left open
    behind (layouts and styles included). benchmarks/play_memory.py measures the memory."""
    import gc
    import weakref

    from ipywidgets.widgets.widget import _instances

    bench = Workbench(dance_a, model, start=True)
    replaced = []
    for k in range(10):
        replaced.append(weakref.ref(bench.engine))
        bench.play(model, dance_a, start=True)
        if k == 0:
            open_after_one = len(_instances)
    bench.engine.stop()
    gc.collect()
    assert [ref() for ref in replaced] == [None] * 10
    assert len(_instances) - open_after_one <= 9, len(_instances) - open_after_one  # at most one a play, of some 200 made
    bench.close()


def test_a_dancer_of_another_skeleton_comes_to_the_same_view_sound_pad_and_downloads(model, dance_a, cmu_dir):
    """Play keeps the four widgets whose browser code the page loaded (anywidget gives a new one only
    two seconds to load it, which a page busy with the new panels can miss): each follows the new
    dancer, the view tells the page to draw the new skeleton, and nothing of the old one drives them."""
    from workbench.core.model.network import AdversarialAutoencoder, weights_of

    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    config = wb.ModelConfig(n_joints=cmu.skeleton.n_joints, hidden=16, dense=16, disc_hidden=16)
    foreign = wb.Model(config, weights_of(AdversarialAutoencoder(config)), cmu.skeleton)
    bench = Workbench(dance_a, model, start=False)
    try:
        old_engine, loaded = bench.engine, bench._loaded()
        before = (bench.view.dancer, bench.view.n_points)
        bench.reach.active.value = True
        bench.reach.pad.x = 30.0  # the old panel's reach
        reached = old_engine.controls.reaches
        bench.play(foreign, cmu, start=False)
        assert bench._loaded() == loaded and all(part.comm is not None for part in loaded)
        assert bench.reach.pad is loaded[2] and bench.record.download is loaded[3] and bench.reach.pad.x == 0.0
        assert bench.view.dancer == before[0] + 1 and bench.view.n_points == len(cmu.skeleton.names) != before[1]
        assert len(bench.view.bones) == 2 * (len(cmu.skeleton.names) - 1) and bench.view.frames == b""
        assert bench.view.engine is bench.sound.engine is bench.engine is not old_engine
        assert bench.view.on_frame not in old_engine.listeners and bench.sound.on_frame not in old_engine.listeners
        frames = bench.engine.render(1)
        packed = np.frombuffer(bench.view.pack(0, frames.rotations[0], frames.positions[0]), np.float32)
        assert packed[1] == len(cmu.skeleton.names)  # the frame the page reads for the new figure
        bench.reach.active.value = True
        bench.reach.pad.x = 20.0  # the new panel reaches on the new engine; the old panel hears the pad no more
        assert [r.target[0] for r in bench.engine.controls.reaches] == [20.0]
        assert old_engine.controls.reaches == reached and [r.target[0] for r in reached] == [30.0]
    finally:
        bench.close()
    assert all(part.comm is None for part in loaded)  # and closed with the workbench


def test_a_refused_action_is_said_beside_its_control_and_in_the_problem_line_until_it_clears(model, dance_a, tmp_path):
    """Three panels' failing buttons (the own dancer's Read with no path, then a file that is no BVH; the
        sensor's connect to a port that is not there; a reach the engine refuses): each message is beside the
        control and at the top of the page, under the panel's title; an action that works (or, for the sensor,
    another port chosen) clears both. After
        Play builds the page again the own-dancer panel (kept) still reaches the new problem line."""
    bench = Workbench(dance_a, model, start=False)
    try:
        own, top = bench.own_dancer, bench.problems
        own.file.value = ""
        own.read.click()
        assert "Give the path of a BVH file first." in own.status.value
        assert "your own dancer: Give the path of a BVH file first." in top.value
        (tmp_path / "notes.bvh").write_text("not a motion\n")
        own.load(tmp_path / "notes.bvh")
        assert "notes.bvh" in own.status.value and "notes.bvh" in top.value
        assert "Give the path" not in top.value
        bench.sensor.port.value = "/dev/does-not-exist"
        bench.sensor.connect.value = True
        assert "live sensor: not connected — cannot open /dev/does-not-exist" in top.value
        bench.reach.status.run(bench.engine.set_reach, "right_hand", (float("nan"), 0, 0))
        assert "reach for a target (position control): " in top.value and bench.reach.status.problem in top.value
        assert top.value.count("⚠") == 3
        wb.save_bvh(dance_a, tmp_path / "dance.bvh")
        own.load(tmp_path / "dance.bvh")
        assert own.status.value == "" and "your own dancer" not in top.value
        bench.sensor.port.value = "/dev/ttyUSB0"  # another port to try
        assert bench.sensor.state.value == "not connected"
        bench.reach.status.run(bench.engine.set_reach, "right_hand", (30, 40, 30))
        assert top.value == ""
        bench.play(model, dance_a, start=False)  # a new page around the same own-dancer panel
        own.load(tmp_path / "notes.bvh")
        assert "your own dancer: " in bench.problems.value and top is not bench.problems
    finally:
        bench.close()


def test_a_take_keeps_the_cameras_keypoints_which_steer_again_as_they_did(model, dance_a, tmp_path):
    """The page's camera frames (51 numbers and the page's clock) during a take come back as its CSV of
    keypoints, frame for frame, offered as a download; fed to a fresh puppeteer they steer the hand to
    the same targets. A take without the camera offers no such file. Never a picture: only keypoints."""
    from workbench.core.engine.camera import CameraPuppeteer, landmarks_from_motion

    seen = landmarks_from_motion(dance_a)[:40]
    bench = Workbench(dance_a, model, start=True)
    try:
        camera, record = bench.camera, bench.record
        record.sent = []
        record.download.send = lambda content, buffers: record.sent.append((content["name"], bytes(buffers[0])))
        record.toggle.value = True
        targets = []
        for k, points in enumerate(seen):
            camera.tracker._on_msg(None, {"type": "landmarks", "points": list(points.reshape(-1)), "t": 100.0 + k / 25}, [])
            targets.append(np.array(bench.engine.controls.reaches[0].target))
            time.sleep(0.05)  # the page's 25 frames/s, a little slower: its clock is read as it was at the first
        record.toggle.value = False
        assert f"and {len(seen)} pictures' keypoints from the camera" in record.line.value
        assert record.buttons["landmarks"].layout.display is None
        record.buttons["landmarks"].click()
        name, data = record.sent[-1]
        assert name.endswith(".csv")
        (tmp_path / name).write_bytes(data)
        header = data.decode().splitlines()[0].split(",")
        assert header[:5] == ["time_s", "frame", "nose_x", "nose_y", "nose_score"] and len(header) == 2 + 51
        rows = np.loadtxt(tmp_path / name, delimiter=",", skiprows=1)
        assert rows.shape == (len(seen), 53)
        assert np.allclose(np.diff(rows[:, 0]), 1 / 25, atol=1e-3) and (np.diff(rows[:, 1]) >= 0).all()
        assert np.allclose(rows[:, 2:].reshape(-1, 17, 3), seen, atol=1e-3, equal_nan=True)

        again = wb.Engine(model, dance_a)
        replayed = CameraPuppeteer(again, camera.joint.value, mirror=camera.mirror.value)
        for t, _, *points in rows:
            replayed.on_landmarks(np.asarray(points), t)
            assert np.allclose(again.controls.reaches[0].target, targets[replayed.frames - 1], atol=1e-3)

        record.toggle.value = True  # a take without the camera: no keypoints to offer
        time.sleep(0.3)
        record.toggle.value = False
        assert record.buttons["landmarks"].layout.display == "none" and "camera" not in record.line.value
    finally:
        bench.close()
