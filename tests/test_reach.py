"""The reach that gets there (#36): the limb's grip on real skeletons, the engine's default reach against the
paper's, the method in the controls, sessions and the panel."""

import numpy as np
import pytest

import workbench as wb
from workbench.core.engine.controls import DEFAULT_PNG
from workbench.core.engine.limb import limb_chain, put_limb_end
from workbench.core.quat import quat_from_axis_angle, quat_rotate


def at(motion, rotations, point):
    return wb.forward_kinematics(rotations, motion.skeleton.offsets, motion.skeleton.parents)[:, point]


@pytest.mark.parametrize(
    "joint, direction", [("right_hand", (1, 0.5, 0.5)), ("left_hand", (0.5, -1, -0.3)), ("left_foot", (0.6, -1, 0))]
)
def test_the_grip_puts_a_hand_or_foot_on_a_target_it_can_reach_turning_only_its_limb(dance_a, joint, direction):
    """Targets 70 % of the limb's length from its upper joint, in a direction of their own, frame by frame."""
    skeleton = dance_a.skeleton
    point = skeleton.index(joint)
    chain = limb_chain(skeleton, point)
    frames = dance_a.rotations[::10]
    positions = at(dance_a, frames, slice(None))
    upper, middle = positions[:, chain[0]], positions[:, chain[1]]
    length = np.linalg.norm(middle - upper, axis=-1) + np.linalg.norm(positions[:, point] - middle, axis=-1)
    target = upper + 0.7 * length[:, None] * np.asarray(direction) / np.linalg.norm(direction)
    turned = put_limb_end(frames, skeleton, point, chain, target)
    np.testing.assert_allclose(at(dance_a, turned, point), target, atol=1e-6)
    changed = np.flatnonzero(np.abs(turned - frames).max(axis=(0, 2)) > 1e-12)
    assert set(changed) <= set(chain)
    np.testing.assert_allclose(np.linalg.norm(turned, axis=-1), 1.0)
    np.testing.assert_allclose(put_limb_end(frames, skeleton, point, chain, target, weight=0.0), frames, atol=1e-12)


def test_beyond_its_length_the_limb_points_straight_at_the_target(dance_a):
    skeleton = dance_a.skeleton
    hand, shoulder = skeleton.index("right_hand"), skeleton.index("right_shoulder")
    far = np.array([150.0, 60.0, 120.0])
    turned = put_limb_end(dance_a.rotations[:20], skeleton, hand, limb_chain(skeleton, hand), far)
    positions = wb.forward_kinematics(turned, skeleton.offsets, skeleton.parents)
    arm = positions[:, hand] - positions[:, shoulder]
    toward = far - positions[:, shoulder]
    cos = (arm * toward).sum(-1) / np.linalg.norm(arm, axis=-1) / np.linalg.norm(toward, axis=-1)
    assert cos.min() > 0.999 and np.linalg.norm(arm, axis=-1).min() > 0.99 * (27.4788 + 25.8947)


def test_where_the_model_left_the_shoulder_too_far_the_spine_leans_and_the_hand_still_gets_there(dance_a):
    """A target the shoulder turned 40 degrees about the chest's base would have within 90 % of the arm's
    length, but the shoulder where it is does not: the chest leans (no more than those 40 degrees), the hand
    lands, and nothing but the chest and the arm turns; a foot's hip hangs from the root, which never leans."""
    skeleton = dance_a.skeleton
    hand, chest = skeleton.index("right_hand"), skeleton.index("chest")
    chain = limb_chain(skeleton, hand)
    frames = dance_a.rotations[::10]
    positions = at(dance_a, frames, slice(None))
    base, shoulder, elbow = positions[:, chest], positions[:, chain[0]], positions[:, chain[1]]
    arm = np.linalg.norm(elbow - shoulder, axis=-1) + np.linalg.norm(positions[:, hand] - elbow, axis=-1)
    tilt = quat_from_axis_angle(np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0]), np.radians(40))
    turned_40 = base + quat_rotate(tilt, shoulder - base)
    away = (turned_40 - shoulder) / np.linalg.norm(turned_40 - shoulder, axis=-1, keepdims=True)
    target = turned_40 + 0.9 * arm[:, None] * away
    assert (np.linalg.norm(target - shoulder, axis=-1) > arm).all()
    turned = put_limb_end(frames, skeleton, hand, chain, target)
    np.testing.assert_allclose(at(dance_a, turned, hand), target, atol=1e-6)
    changed = np.flatnonzero(np.abs(turned - frames).max(axis=(0, 2)) > 1e-12)
    assert set(changed) == {chest, *chain}
    lean = 2 * np.degrees(np.arccos(np.clip(np.abs((turned[:, chest] * frames[:, chest]).sum(-1)), 0, 1)))
    assert lean.max() < 40.5, lean
    foot = skeleton.index("left_foot")
    far = put_limb_end(frames, skeleton, foot, limb_chain(skeleton, foot), (0, -200, 80))
    assert set(np.flatnonzero(np.abs(far - frames).max(axis=(0, 2)) > 1e-12)) <= set(limb_chain(skeleton, foot))


def test_the_grip_knows_the_limbs_of_a_cmu_skeleton_and_none_for_a_head(cmu_dir):
    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    skeleton = cmu.skeleton
    for joint, target in (("right_hand", (20, 20, 25)), ("left_foot", (10, -60, -20))):
        point = skeleton.index(joint)
        chain = limb_chain(skeleton, point)
        assert chain is not None and all(c < skeleton.n_joints for c in chain)
        turned = put_limb_end(cmu.rotations[100:104], skeleton, point, chain, target)
        assert np.linalg.norm(at(cmu, turned, point) - target, axis=-1).max() < 1e-3
    assert limb_chain(skeleton, skeleton.index("head")) is None


def hand_distance(model, motion, target, method, seconds=2.0, png=None):
    engine = wb.Engine(model, motion)
    engine.render(50)
    engine.set_reach("right_hand", target, png=png, method=method)
    frames = engine.render(int(seconds * 50))
    hand = motion.skeleton.index("right_hand")
    return np.linalg.norm(frames.positions[50:, hand] - target, axis=1), engine


def test_the_engine_reaches_by_the_grip_and_the_paper_method_stays_selectable(model, dance_a, dance_b):
    """A right-hand position of dance_b, played from dance_a (the issue's own case): the paper's reach ends tens
    of centimetres away, the grip on it from a second after it was set."""
    target = dance_b.positions()[90, dance_b.skeleton.index("right_hand")]
    gripped, engine = hand_distance(model, dance_a, target, None)
    assert engine.controls.reaches[0].method == "grip" and engine.controls.reaches[0].png == DEFAULT_PNG["grip"]
    paper, engine = hand_distance(model, dance_a, target, "paper")
    assert engine.controls.reaches[0].png == 20
    assert np.median(gripped) < 1.0 and np.median(paper) > 15, (np.median(gripped), np.median(paper))


def test_the_grip_takes_hold_within_a_second_and_a_weaker_sca_holds_less(model, dance_a):
    target = np.array([30.0, 40.0, 40.0])
    engine = wb.Engine(model, dance_a)
    engine.render(40)
    engine.set_reach("right_hand", target, sca=1.0)
    hand = dance_a.skeleton.index("right_hand")
    distance = np.linalg.norm(engine.render(50).positions[:, hand] - target, axis=1)
    assert distance[0] > 5 and distance[-1] < 1, distance  # it moves there, no jump on the first frame
    assert np.abs(np.diff(distance)).max() < 15  # cm a frame
    engine.set_reach("right_hand", sca=0.5)
    half = np.linalg.norm(engine.render(100).positions[50:, hand] - target, axis=1)
    assert np.median(half) > 3, "sca 0.5 holds the hand only part of the way"
    engine.set_reach("right_hand", sca=-1.0)  # pushed away: the paper's latent difference, nothing held
    assert engine.controls.reaches[0].by_difference and engine.controls.steering
    away = np.linalg.norm(engine.render(100).positions[50:, hand] - target, axis=1)
    assert np.median(away) > np.median(half) + 5, (np.median(away), np.median(half))


def test_the_gripping_body_takes_a_pose_it_was_recorded_in_and_gives_the_dance_back_smoothly(model, dance_a):
    """Targets a few centimetres from where dance_a's right hand has been: holding them, the body stays as near
    the recorded poses as the plain stream (the benchmark's realism, goal 1.5x), nearer than the paper's
    reach leaves it; let go, it is the plain dance again within a second, with no jump on the way."""
    from workbench.core.performance.perform import nearest_pose_cm

    hand = dance_a.skeleton.index("right_hand")

    def played(target, method):
        engine = wb.Engine(model, dance_a)
        engine.render(50)
        if target is not None:
            engine.set_reach("right_hand", target, method=method)
        return engine, engine.render(150).positions

    plain_engine, plain = played(None, None)
    ratios = {"grip": [], "paper": []}
    for frame in (10, 40, 70):
        target = dance_a.positions()[frame, hand] + (5.0, 0.0, 0.0)
        for method in ratios:
            engine, held = played(target, method)
            ratios[method].append(nearest_pose_cm(held, dance_a) / nearest_pose_cm(plain, dance_a))
    grip, paper = np.mean(ratios["grip"]), np.mean(ratios["paper"])
    assert grip < 1.5 and grip < paper, ratios
    engine, _ = played(target, "grip")
    engine.clear_reach()
    after, again = engine.render(100).positions, plain_engine.render(100).positions
    assert np.abs(after[50:] - again[50:]).max() < 1.0  # cm: the plain dance
    fastest = np.linalg.norm(np.diff(again, axis=0), axis=-1).max()  # the dance's own quickest frame (cm)
    assert np.linalg.norm(np.diff(after[:20], axis=0), axis=-1).max() < fastest  # an arm let go at once: 53 cm


def test_the_gripping_body_arrives_within_a_quarter_second_and_then_holds_still(model, dance_a):
    """The body passes to the recorded pose in `Grip.PASSAGE` steps, in a straight line, where a pole's tail
    kept it moving for half a second: from the seventh step on (the blender's and the notch's overlap
    after the third) the body before the limb moves by less than a quarter of a centimetre a step (the
    pole's: up to 4 cm), and by the last step less than 0.05 cm."""
    hand = dance_a.skeleton.index("right_hand")
    skeleton = dance_a.skeleton
    for frame in (10, 40, 70):
        engine = wb.Engine(model, dance_a)
        engine.render(40)
        engine.set_reach("right_hand", dance_a.positions()[frame, hand] + (5.0, 0.0, 0.0))
        bodies = [wb.forward_kinematics(engine.step().grips.ungripped, skeleton.offsets, skeleton.parents) for _ in range(10)]
        moved = [np.linalg.norm(b - a, axis=-1).max() for a, b in zip(bodies, bodies[1:])]
        assert moved[0] > 10 and max(moved[6:]) < 0.25 and moved[-1] < 0.05, (frame, np.round(moved, 2))


def test_a_bad_method_is_refused_by_name(model, dance_a):
    engine = wb.Engine(model, dance_a)
    with pytest.raises(wb.ControlError, match="method must be one of 'grip', 'paper', got 'teleport'"):
        engine.set_reach("right_hand", (0, 40, 30), method="teleport")
    assert engine.controls.reaches == ()


def test_sessions_keep_the_method_and_an_older_record_replays_the_papers(model, dance_a, tmp_path):
    from workbench.core.performance.session import SessionRecorder, load_session, replay

    engine = wb.Engine(model, dance_a, seed=3)
    recorder = SessionRecorder(engine)
    engine.render(20)
    engine.set_reach("right_hand", (30, 40, 30))
    engine.render(40)
    engine.set_reach("left_hand", (30, 40, -30), method="paper")
    played = engine.render(40)
    recorder.save(tmp_path / "session.json")
    session = load_session(tmp_path / "session.json")
    assert [r["method"] for r in session["timeline"][-1]["controls"]["reaches"]] == ["grip", "paper"]
    again, _ = replay(session)
    np.testing.assert_array_equal(again.rotations[-40:], played.rotations)
    for entry in session["timeline"]:  # a file of before the grip: its reaches were the paper's
        for r in entry["controls"]["reaches"]:
            del r["method"]
    _, older = replay(session)
    assert {r.method for r in older.controls.reaches} == {"paper"}
