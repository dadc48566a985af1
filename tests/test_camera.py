"""The camera as puppeteer, headless: landmarks that a camera in front of a real recording would track
(`landmarks_from_motion`: DeepMimic's dancer, CMU's subject) steer the dancer's joint through
`CameraPuppeteer`, as the page and OSC feed it; mirror, scale by body size, neutral, smoothing, losing and
finding the joint, a second person, and bad input."""

import threading
import time

import numpy as np
import pytest

import workbench as wb
from workbench.core.engine.camera import KEYPOINTS, UP, CameraPuppeteer, OneEuro, as_keypoints, landmarks_from_motion
from workbench.core.quat import quat_rotate

WRIST, SHOULDER = KEYPOINTS.index("right_wrist"), KEYPOINTS.index("right_shoulder")


@pytest.fixture
def engine(model, dance_b):
    return wb.Engine(model, dance_b)


@pytest.fixture(scope="module")
def seen(dance_b):
    """dance_b as a camera in front of the dancer sees it: (frames, 17, 3)."""
    return landmarks_from_motion(dance_b)


def target(engine, joint="right_hand"):
    (reach,) = [r for r in engine.controls.reaches if r.name == joint]
    return np.array(reach.target)


def feed(camera, frames, start=0.0, fps=30.0):
    for k, person in enumerate(frames):
        camera.on_landmarks(person, t=start + k / fps)


def test_a_recorded_dancer_seen_by_the_camera_puts_the_target_where_its_own_hand_went(engine, seen, dance_b):
    """Not mirrored, the dancer's right hand follows the person's right wrist: over dance_b, the target's up
    and sideways are the recorded hand's within the shoulder's own sway (the depth is the anchor's)."""
    camera = CameraPuppeteer(engine, mirror=False, steady_hz=None)  # no smoothing
    hand = dance_b.positions()[:, dance_b.skeleton.index("right_hand")]
    frame = np.stack([UP, camera._dancer["right"]], axis=1)  # up and the dancer's right, as the picture shows them
    errors = []
    for k, person in enumerate(seen):
        camera.on_landmarks(person, t=k / 50)
        errors.append((target(engine) - hand[k]) @ frame)
    errors = np.abs(errors)
    assert camera.dancer_joint == "right_hand" and camera.status == "following the right wrist"
    assert np.median(errors, axis=0).max() < 4, np.median(errors, axis=0)
    assert np.percentile(errors, 95) < 15


def test_mirrored_the_other_hand_moves_to_the_other_side(engine, seen):
    plain, mirrored = CameraPuppeteer(engine, mirror=False, steady_hz=None), None
    plain.on_landmarks(seen[40], t=0)
    as_you = target(engine, "right_hand") - plain._dancer["anchor"]
    plain.stop()
    mirrored = CameraPuppeteer(engine, mirror=True, steady_hz=None)
    mirrored.on_landmarks(seen[40], t=0)
    assert mirrored.dancer_joint == "left_hand" and [r.name for r in engine.controls.reaches] == ["left_hand"]
    mirror_image = target(engine, "left_hand") - mirrored._dancer["anchor"]
    right = plain._dancer["right"]
    np.testing.assert_allclose(mirror_image, as_you - 2 * (as_you @ right) * right, atol=1e-9)  # across its middle


@pytest.mark.parametrize("scale_by", ["shoulders", "torso"])
def test_a_person_nearer_the_camera_or_elsewhere_in_the_picture_steers_the_same(engine, seen, scale_by):
    camera = CameraPuppeteer(engine, scale_by=scale_by, steady_hz=None)
    camera.on_landmarks(seen[60], t=0)
    here = target(engine, "left_hand")
    nearer = seen[60].copy()
    nearer[:, :2] = nearer[:, :2] * 2.5 + [-300, -150]  # twice and a half as big, elsewhere
    camera.on_landmarks(nearer, t=0.1)
    np.testing.assert_allclose(target(engine, "left_hand"), here, atol=1e-6)


def test_neutral_puts_the_hand_where_it_usually_is_and_moves_it_from_there(engine, seen, dance_b):
    camera = CameraPuppeteer(engine, mirror=False, steady_hz=None)
    person = seen[10].copy()
    camera.on_landmarks(person, t=0)
    camera.set_neutral()
    camera.on_landmarks(person, t=0.1)
    positions = np.median(dance_b.positions(), axis=0)
    usual = positions[dance_b.skeleton.index("right_hand")]
    np.testing.assert_allclose(target(engine), usual, atol=1e-6)
    shoulders = np.linalg.norm(person[5, :2] - person[6, :2])
    person[WRIST, 1] -= 0.5 * shoulders  # the wrist half a shoulder width higher in the picture
    camera.on_landmarks(person, t=0.2)
    dancer_shoulders = np.linalg.norm(
        positions[dance_b.skeleton.index("left_shoulder")] - positions[dance_b.skeleton.index("right_shoulder")]
    )
    np.testing.assert_allclose(target(engine) - usual, [0, 0.5 * dancer_shoulders, 0], atol=1e-6)


def test_smoothing_steadies_a_trembling_wrist_and_follows_a_move(engine, seen):
    rng = np.random.default_rng(0)
    frames = np.repeat(seen[30:31], 90, axis=0)
    frames[:, WRIST, :2] += rng.normal(0, 3, (90, 2))  # 3 px of tremor, a still person
    raw, smooth = CameraPuppeteer(engine, steady_hz=None), []
    targets_raw = []
    for k, person in enumerate(frames):
        raw.on_landmarks(person, t=k / 30)
        targets_raw.append(target(engine, "left_hand"))
    raw.stop()
    camera = CameraPuppeteer(engine)  # the default smoothing
    for k, person in enumerate(frames):
        camera.on_landmarks(person, t=k / 30)
        smooth.append(target(engine, "left_hand"))
    assert np.std(np.array(smooth)[30:], axis=0)[1:].max() < 0.5 * np.std(np.array(targets_raw)[30:], axis=0)[1:].max()
    moved = frames[-1].copy()
    moved[WRIST, 1] -= 100  # a quick move up: more than half of it in the first picture, all of it within half a second
    first = []
    for k in range(15):
        camera.on_landmarks(moved, t=3 + k / 30)
        first = first or [target(engine, "left_hand")[1]]
    raw.on_landmarks(moved, t=0)
    camera.check(3.5)
    assert camera.holding
    shoulders = camera._dancer["shoulders"] / np.linalg.norm(moved[5, :2] - moved[6, :2])
    assert target(engine, "left_hand")[1] - smooth[-1][1] > 0.9 * 100 * shoulders
    assert first[0] - smooth[-1][1] > 0.5 * (target(engine, "left_hand")[1] - smooth[-1][1])


def test_one_euro_is_steady_still_and_quick_moving():
    f = OneEuro(steady_hz=1.0, quick=0.05)
    assert f([0.0], 0.0) == [0.0]
    still = [f([1.0], k / 30)[0] for k in range(1, 4)]
    assert 0 < still[0] < still[-1] < 1  # a step is approached, not jumped to
    assert f([5.0], 0.0) == pytest.approx(still[-1])  # a time that does not advance changes nothing


def test_a_joint_not_seen_lets_go_after_a_moment_and_takes_hold_again(engine, seen):
    camera = CameraPuppeteer(engine, release_after=0.5)
    feed(camera, seen[:10])
    assert camera.holding and engine.controls.reaches
    hidden = seen[10:40].copy()
    hidden[:, WRIST, 2] = 0.1  # the tracker is not sure of the wrist (behind the back)
    feed(camera, hidden[:10], start=10 / 30)
    assert engine.controls.reaches and "the right wrist is not seen" in camera.status  # a moment: kept
    feed(camera, hidden[10:], start=20 / 30)
    assert engine.controls.reaches == () and camera.status == "let go: the right wrist is not seen (out of the picture or hidden)"
    feed(camera, seen[40:45], start=40 / 30)
    assert [r.name for r in engine.controls.reaches] == ["left_hand"] and camera.status == "following the right wrist"


def test_a_person_leaving_the_picture_lets_go_when_no_frames_come_either(engine, seen):
    camera = CameraPuppeteer(engine, release_after=0.5)
    feed(camera, seen[:5])
    camera.on_landmarks([], t=0.2)  # the tracker sees no one
    assert camera.status.startswith("no one seen") and engine.controls.reaches
    camera.check(now=0.5)
    assert engine.controls.reaches
    camera.check(now=5 / 30 + 0.6)  # and then nothing at all (the page closed)
    assert engine.controls.reaches == () and camera.status == "let go: the right wrist not seen for 0.6 s"


def test_a_second_person_in_the_picture_does_not_take_over(engine, seen):
    camera = CameraPuppeteer(engine, steady_hz=None)
    feed(camera, seen[:3])
    before = target(engine, "left_hand")
    other = seen[80].copy()
    other[:, :2] = other[:, :2] * 1.6 + [250, -100]  # a bigger person, nearer the camera, to the side
    for k in range(5):
        camera.on_landmarks([other, seen[2]], t=1 + k / 30)
    np.testing.assert_allclose(target(engine, "left_hand"), before, atol=1e-6)
    fresh = CameraPuppeteer(engine, steady_hz=None)  # with no one tracked yet, the biggest is taken
    fresh.on_landmarks([seen[2], other], t=0)
    assert fresh.tracked == pytest.approx(other[[5, 6], :2].mean(axis=0))


def test_the_forearm_turns_the_dancers_forearm_that_way(engine, dance_b, seen):
    camera = CameraPuppeteer(engine, mode="orientation", mirror=False, steady_hz=None)
    assert camera.dancer_joint == "right_elbow"
    person = seen[0].copy()
    person[WRIST, :2] = person[KEYPOINTS.index("right_elbow"), :2] + [0, -80]  # the forearm straight up
    camera.on_landmarks(person, t=0)
    bone = dance_b.skeleton.offsets[dance_b.skeleton.index("right_hand")]

    def pointing():  # where the forearm points in the world, its upper arm as it usually is
        local = quat_rotate(engine.controls.orientation.quat, bone / np.linalg.norm(bone))
        return quat_rotate(camera._dancer["parent"], local)

    np.testing.assert_allclose(pointing(), UP, atol=1e-9)
    person[WRIST, :2] = person[KEYPOINTS.index("right_elbow"), :2] + [-80, 0]  # to the person's right
    camera.on_landmarks(person, t=0.1)
    np.testing.assert_allclose(pointing(), camera._dancer["right"], atol=1e-9)
    camera.set_neutral()
    camera.on_landmarks(person, t=0.2)
    np.testing.assert_allclose(engine.controls.orientation.quat, camera._dancer["usual"], atol=1e-9)
    camera.stop()
    assert engine.controls.orientation is None


def test_a_skeleton_of_other_names_is_steered_by_its_roles(cmu_dir):
    """CMU's subject (Hips, RightArm, …, a clavicle between chest and shoulder) with an untrained model of
    its skeleton: the camera in front of its own recording steers its right hand where it went."""
    from workbench.core.model.network import AdversarialAutoencoder, weights_of

    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    config = wb.ModelConfig(n_joints=cmu.skeleton.n_joints, hidden=16, dense=16, disc_hidden=16)
    engine = wb.Engine(wb.Model(config, weights_of(AdversarialAutoencoder(config)), cmu.skeleton), cmu)
    camera = CameraPuppeteer(engine, mirror=False, steady_hz=None)
    seen = landmarks_from_motion(cmu)
    hand = cmu.positions()[:, cmu.skeleton.index("right_hand")]
    frame = np.stack([UP, camera._dancer["right"]], axis=1)
    errors = []
    for k in range(0, cmu.n_frames, 10):
        camera.on_landmarks(seen[k], t=k / 50)
        errors.append(np.abs((target(engine) - hand[k]) @ frame))
    assert np.median(errors) < 6, np.median(errors, axis=0)


def test_bad_landmarks_are_unseen_or_refused_by_name(engine, seen):
    camera = CameraPuppeteer(engine)
    broken = seen[0].copy()
    broken[WRIST] = np.nan
    camera.on_landmarks(broken, t=0)
    assert "the right wrist is not seen" in camera.status and not engine.controls.reaches
    person = {name: seen[0][k] for k, name in enumerate(KEYPOINTS) if name != "right_wrist"}
    camera.on_landmarks(person, t=0.1)
    assert "the right wrist is not seen" in camera.status
    camera.on_landmarks(seen[0], t=0.2)
    held = target(engine, "left_hand")
    with pytest.raises(wb.ControlError, match=r"shape \(16, 3\)"):
        camera.on_landmarks(seen[0][:16], t=0.3)
    camera.on_landmarks(list(seen[1].reshape(-1)), t=0.25)  # 51 numbers in a row, as the page sends them
    held = target(engine, "left_hand")
    with pytest.raises(wb.ControlError, match="unknown keypoint 'right_hand'"):
        camera.on_landmarks({"right_hand": (1, 2, 1)}, t=0.3)
    with pytest.raises(wb.ControlError, match="right_wrist must be"):
        as_keypoints({"right_wrist": (1, 2)})
    with pytest.raises(wb.ControlError, match="'right_nose' cannot steer"):
        CameraPuppeteer(engine, person_joint="right_nose")
    with pytest.raises(wb.ControlError, match="end site"):
        CameraPuppeteer(engine, mode="orientation", dancer_joint="right_hand")
    camera.on_landmarks(seen[5], t=0.1)  # older than the last frame: dropped
    assert camera.dropped == 1 and np.array_equal(target(engine, "left_hand"), held)


def test_landmarks_once_a_second_still_steer_and_stay_smooth(engine, seen):
    camera = CameraPuppeteer(engine, release_after=1.5)
    for k in range(0, 60, 6):
        camera.on_landmarks(seen[k], t=k / 6)
        camera.check(now=k / 6 + 0.99)
        assert camera.holding and np.isfinite(target(engine, "left_hand")).all()


def test_a_flood_of_landmarks_never_freezes_the_dancer(engine, seen):
    """Thirty thousand frames or more from another thread as fast as they come, for two seconds at least,
    while the engine plays live, each stamped by the kernel's clock as OSC's are (the page's carry the
    tracker's, at its own pace): the dancer's frames go on, frames that came too close together are dropped,
    and the last target is the last frame's. Stamped 1 ms apart instead while 44,000-62,000 came a second, a
    flood steered 5,000-7,000 times a second and the dancer kept 9-50 frames/s of 50; stamped by the clock,
    49.5-50.5 in eight runs (docs/results.md, *A flood stamped by the clock*)."""
    camera = CameraPuppeteer(engine, steady_hz=None)
    frames, sent = [], []
    engine.add_listener(lambda index, rotations, positions: frames.append(time.monotonic()))
    engine.start()
    try:
        time.sleep(0.5)
        done = threading.Event()

        def flood():  # two seconds at least: a quick machine sends the thirty thousand in a third of one
            k = 0
            while k < 30_000 or time.monotonic() - began < 2.0:
                camera.on_landmarks(seen[k % len(seen)])
                k += 1
            sent.append(k)
            done.set()

        began, count = time.monotonic(), len(frames)
        threading.Thread(target=flood, daemon=True).start()
        assert done.wait(60)
        seconds = time.monotonic() - began
        assert (len(frames) - count) / seconds > 40, ((len(frames) - count) / seconds, seconds)
    finally:
        engine.stop()
    camera.check()  # the newest frame steers (the panel checks four times a second)
    last = CameraPuppeteer(engine, steady_hz=None)
    last.on_landmarks(seen[(sent[0] - 1) % len(seen)], t=0)
    assert camera.frames == sent[0] and camera.dropped > 0.8 * sent[0]
    np.testing.assert_allclose(target(engine, "left_hand"), last.latest)


def test_osc_feeds_the_camera(engine, seen):
    pytest.importorskip("pythonosc")
    from workbench.devices.osc import OscBridge

    camera = CameraPuppeteer(engine)
    bridge = OscBridge(engine, camera=camera, send=None, listen=None)
    assert bridge.handle("/workbench/camera/landmarks", tuple(seen[3].reshape(-1)))
    assert camera.holding and engine.controls.reaches
    assert bridge.handle("/workbench/camera/neutral", ())
    assert not bridge.handle("/workbench/camera/landmarks", (1.0, 2.0))
    assert "expected 17 keypoints of (x, y, score), got an array of shape (2,)" in bridge.last_problem
    assert bridge.handle("/workbench/camera/off", ()) and engine.controls.reaches == ()
    assert not OscBridge(engine, send=None, listen=None).handle("/workbench/camera/off", ())


def test_the_panel_steers_the_joint_chosen_from_the_pages_frames_and_says_a_refusal(engine, seen):
    """The camera panel headless, fed as the page feeds it (51 numbers and the page's own clock): the
    dancer's joint chosen steers, a setting the mapping refuses is said beside the controls, and with
    no frames the joint is let go on the panel's own timer."""
    from workbench.widgets import CameraPanel

    panel = CameraPanel(engine)
    try:
        assert panel.dancer in panel.children and panel.puppeteer.dancer_joint == "left_hand"  # the same limb, mirrored
        panel.dancer.value = "right_hand"
        panel.tracker._on_msg(None, {"type": "landmarks", "points": list(seen[0].reshape(-1)), "t": 5000.0}, [])
        assert [r.name for r in engine.controls.reaches] == ["right_hand"] and panel.tracker.received == 1
        held = panel.puppeteer
        panel.steady.value, panel.quick.value = 2.5, 0.1  # the smoothing's two settings: the joint stays held
        assert panel.puppeteer is held and held.holding and engine.controls.reaches
        assert (held.smoothing.steady_hz, held.smoothing.quick) == (2.5, 0.1)
        panel.refresh()
        assert "→ the dancer's right hand" not in panel.state.value  # the page has not said it tracks
        panel.mode.value = "orientation"  # the right hand is an end site here: it cannot be held
        assert "end site" in panel.status.value and panel.puppeteer is None and engine.controls.reaches == ()
        panel.dancer.value = ""
        assert panel.puppeteer.dancer_joint == "left_elbow" and panel.status.value == ""
        panel.tracker._on_msg(None, {"type": "landmarks", "points": list(seen[1].reshape(-1)), "t": 5000.1}, [])
        assert engine.controls.orientation.name == "left_elbow"
        panel.puppeteer.release_after = 0.05
        time.sleep(0.1)
        panel.refresh()  # no frames since: let go
        assert engine.controls.orientation is None and panel.puppeteer.status.startswith("let go")
    finally:
        panel.close()


def test_the_latency_benchmark_times_the_chain_to_the_hand_not_to_the_ball():
    """`benchmarks/camera_latency.py`'s parts for one turn of the sensor, from the view's logs: the target
    arrives across (z from -10 to +10 cm) 50 ms after the turn, the ball is drawn across 40 ms later, and the
    hand, drawn on its way, crosses the target's middle 60 ms after the ball."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    from camera_latency import sensor_chain

    arrived = [(0, 0, 0, -10), (100, 0, 0, 10)]
    shown = [(10, 0, 0, -10), (140, 0, 0, 10)]
    hand = [(10, 0, 0, -9), (140, 0, 0, -2), (200, 0, 0, 9)]
    parts = sensor_chain([50], arrived, shown, hand)
    assert parts["steps"] == 1
    assert parts["to the kernel and back"] == 50 and parts["drawing"] == 40 and parts["the ball drawn"] == 90
    assert parts["the hand after the ball"] == 60 and parts["the whole chain"] == 150


def test_the_latency_benchmark_reads_the_pages_thread_from_a_trace():
    """`benchmarks/camera_latency.py`'s summary of a Chromium trace: over 100 ms, the page's thread in tasks
    for 60 ms, 30 of them copying the view's picture in two copies; the compositor's two frames 4 and 6 ms.
    A worker's tasks and another process's thread of the same name with fewer tasks are not counted."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    from camera_latency import page_threads

    def thread(pid, tid, name):
        return {"ph": "M", "name": "thread_name", "pid": pid, "tid": tid, "args": {"name": name}}

    def task(pid, tid, name, ts, dur):
        return {"ph": "X", "pid": pid, "tid": tid, "name": name, "ts": ts * 1000, "dur": dur * 1000}

    events = [thread(1, 1, "CrRendererMain"), thread(1, 2, "DedicatedWorker thread"), thread(2, 1, "CrRendererMain")]
    events += [thread(3, 5, "VizCompositorThread")]
    events += [task(1, 1, "ThreadControllerImpl::RunTask", 0, 40), task(1, 1, "GLES2::ReadPixels", 5, 20)]
    events += [task(1, 1, "ThreadControllerImpl::RunTask", 60, 20), task(1, 1, "GLES2::ReadPixels", 62, 10)]
    events += [task(1, 2, "ThreadControllerImpl::RunTask", 0, 100), task(2, 1, "ThreadControllerImpl::RunTask", 0, 5)]
    events += [task(3, 5, "Display::DrawAndSwap", 10, 4), task(3, 5, "Display::DrawAndSwap", 70, 6)]
    seen = page_threads(events)
    assert seen["page_thread_busy"] == pytest.approx(0.6) and seen["page_thread_copying"] == pytest.approx(0.3)
    assert seen["webgl_copy_ms"] == pytest.approx(15) and seen["compositor_ms"] == pytest.approx(5)
