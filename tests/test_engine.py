"""The engine on the shipped model and the bundled dance clips: controls do what the paper says."""

import logging
import sys
import threading
import time
import types

import numpy as np
import pytest

import workbench as wb
from workbench.core.engine.live_clock import LiveClock
from workbench.core.engine.step import encode as encode_passes
from workbench.core.motion.motion import windows
from workbench.core.quat import quat_angle


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


def plain_stream(model, motion, n):
    return wb.Engine(model, motion).render(n)


def test_without_controls_the_dancer_follows_the_recording(model, dance_b):
    frames = plain_stream(model, dance_b, 120)
    error = np.linalg.norm(frames.positions - dance_b.positions()[:120], axis=-1).mean()
    assert error <= 1.5 * model.card["metrics"]["validation"]["position_error_cm"]
    assert ((frames.rotations[1:] * frames.rotations[:-1]).sum(-1) > 0.9).all(), "a smooth, sign-continuous stream"


def test_orientation_control_shows_at_enc_equal_int_and_is_pulled_back_at_int_0(model, dance_b):
    """An orientation the right shoulder takes in dance_a, held while dance_b plays: at enc = int every
    pass holds it, so the blended stream shows it; at int = 0 it is never written: iterative autoencoding
    alone, the same stream as no control at equal enc (the paper's "enc 5 int 0")."""
    joint = dance_b.skeleton.index("right_shoulder")
    target = wb.load_motion("deepmimic:dance_a").rotations[40, joint]
    plain = plain_stream(model, dance_b, 100).rotations[8:]
    errors = {}
    for overwrite in (10, 5, 0):
        engine = wb.Engine(model, dance_b)
        engine.set_orientation("right_shoulder", quat=target, enc=10, int=overwrite)
        rotations = engine.render(100).rotations[8:]
        errors[overwrite] = np.degrees(quat_angle(rotations[:, joint], target)).mean()
        if overwrite == 10:
            others = np.delete(np.arange(rotations.shape[1]), joint)
            assert np.degrees(quat_angle(rotations[:, others], plain[:, others])).mean() > 5, (
                "the model moves the body around the joint"
            )
        if overwrite == 0:
            alone = wb.Engine(model, dance_b)
            alone.set_iterations(enc=10)
            np.testing.assert_array_equal(rotations, alone.render(100).rotations[8:])
    assert errors[10] < 3.0, errors
    assert errors[0] > errors[10] + 15, errors


@pytest.mark.parametrize("enc", range(1, 11))
def test_int_counts_the_passes_in_which_the_joint_is_overwritten(model, dance_b, enc):
    """Every enc/int pair of the paper's figure 2: pass k's input holds the joint exactly when k < int."""
    engine = wb.Engine(model, dance_b)
    window = dance_b.rotations[:8]
    inputs = []
    encode = engine._codec.encode
    engine._codec.encode = lambda x: (inputs.append(x.copy()), encode(x))[1]
    joint = dance_b.skeleton.index("right_shoulder")
    quat = np.array([0.5, 0.5, -0.5, 0.5])
    for overwrite in range(enc + 1):
        engine.set_orientation("right_shoulder", quat=quat, enc=enc, int=overwrite)
        inputs.clear()
        encode_passes(engine._codec, engine.controls, window)
        held = [bool(np.allclose(x[:, joint], quat, atol=1e-6)) for x in inputs]
        assert held == [k < overwrite for k in range(enc)], (enc, overwrite, held)


def test_the_glide_leaves_the_plain_stream_as_the_papers_and_settles_on_the_papers_encoding(model, dance_b):
    """With no control the glide adds nothing (the plain stream is the paper's, bit for bit); under a held
    joint and a reach on a still window it closes the gap to the paper's encoding by its pole each step."""
    glided, unglided = wb.Engine(model, dance_b), wb.Engine(model, dance_b, glide=None)
    assert np.array_equal(glided.render(60).rotations, unglided.render(60).rotations)
    engine = wb.Engine(model, dance_b)
    engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=10, int=10)
    c, window = engine.controls, dance_b.rotations[:8]
    shift = np.linspace(-0.5, 0.5, model.config.latent_dim)  # what a reach would add
    papers = encode_passes(model.codec, c, window) + shift
    added, gaps = np.zeros(model.config.latent_dim), []
    for _ in range(8):
        z = encode_passes(model.codec, c, window)
        z, added = wb.core.engine.step.glide(
            wb.core.engine.step.plain_encoding(model.codec, c, window, z), z, shift, added, wb.Engine.GLIDE
        )
        gaps.append(np.linalg.norm(z - papers))
    assert np.allclose(np.array(gaps[1:]) / gaps[:-1], wb.Engine.GLIDE, rtol=1e-6), gaps
    with pytest.raises(ValueError, match="glide's pole"):
        wb.Engine(model, dance_b, glide=1.0)


def test_the_alignment_turns_back_a_share_of_the_disagreement_that_the_controls_add(model, dance_b):
    """A controlled window turned 10° away from the stream, where the plain window agrees with the plain
    stream, comes in turned 10° less the alignment's share; the held joint, set at int = enc, stays as set."""
    from workbench.core.motion.blend import StreamBlender
    from workbench.core.quat import quat_angle, quat_from_axis_angle, quat_mul

    engine, share = wb.Engine(model, dance_b), 0.5
    engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=10, int=10)
    recording, held = dance_b.rotations, dance_b.skeleton.index("right_shoulder")
    stream, plain_stream = StreamBlender(8, 4), StreamBlender(8, 4)
    stream.push(recording[:8]), plain_stream.push(recording[:8])
    plain = recording[4:12]  # agrees with the stream where they overlap
    turned = quat_mul(quat_from_axis_angle(np.array([0.6, 0.8, 0.0]), np.radians(10.0)), plain)
    aligned = wb.core.engine.step.align(turned, plain, stream, plain_stream, share, engine.controls)
    left = np.degrees(quat_angle(stream.disagreement(aligned), np.array([1.0, 0, 0, 0])))
    others = np.arange(dance_b.skeleton.n_joints) != held
    assert np.allclose(left[others], 10 * (1 - share), atol=1e-6) and left[held] == pytest.approx(10, abs=1e-6)
    assert np.allclose(wb.core.engine.step.align(plain, plain, stream, plain_stream, share, engine.controls), plain)


def test_with_no_joint_held_or_reaching_the_alignment_leaves_the_stream_and_lets_go_after_one(model, dance_b):
    """No control: the stream is the paper's, bit for bit; iterative autoencoding alone, or a joint chosen
    at int = 0, as without the alignment. A released control: within a second the stream is again the
    one the engine would play without the alignment."""
    aligned, unaligned = wb.Engine(model, dance_b, align=0.5), wb.Engine(model, dance_b, glide=None)
    assert np.array_equal(aligned.render(60).rotations, unaligned.render(60).rotations)
    aligned, unaligned, during = wb.Engine(model, dance_b, align=0.5), wb.Engine(model, dance_b, align=None), {}
    for engine in (aligned, unaligned):
        engine.set_iterations(enc=5)
        first = engine.render(60).rotations
        engine.set_orientation("right_shoulder", euler=(0, 0, -120), int=0)
        assert not engine.controls.steering
        during[engine] = np.concatenate([first, engine.render(60).rotations])
    assert np.array_equal(during[aligned], during[unaligned])
    aligned, unaligned = wb.Engine(model, dance_b, align=0.5), wb.Engine(model, dance_b, align=None)
    for engine in (aligned, unaligned):
        engine.set_reach("right_hand", (40.0, 70.0, 40.0), method="paper")
        during[engine] = engine.render(200).rotations
        engine.clear_reach()
        engine.render(50)
    assert np.abs(during[aligned] - during[unaligned]).max() > 0.01
    assert np.allclose(aligned.render(80).rotations, unaligned.render(80).rotations, atol=1e-5)
    for engine in (aligned, unaligned):  # a grip's body is a recorded pose, which the alignment leaves as it is
        engine.set_reach("right_hand", (40.0, 70.0, 40.0), method="grip")
        assert not engine.controls.steering
        during[engine] = engine.render(100).rotations
    # to the last bits that the released reach's alignment left in the notch's memory (1.7e-18 here)
    assert np.allclose(during[aligned], during[unaligned], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="alignment's share"):
        wb.Engine(model, dance_b, align=1.0)


def test_the_engine_aligns_as_the_models_card_says(model, dance_b):
    """By default the engine takes the alignment's share from the model's card (`perform.alignment_for`):
    none for the shipped model, whose body does not tremble under its controls."""
    assert model.align is None and wb.Engine(model, dance_b).align is None
    card = {**model.card, "engine": {**model.card.get("engine", {}), "align": 0.5}}
    trembling = wb.core.model.trained.Model(model.config, model.weights, model.skeleton, card)
    assert wb.Engine(trembling, dance_b).align == 0.5 and wb.Engine(trembling, dance_b, align=None).align is None
    with pytest.raises(ValueError, match="None or 'model'"):
        wb.Engine(model, dance_b, align="card")


def test_position_control_approaches_with_positive_sca_and_leaves_with_negative(model, dance_b):
    hand = dance_b.skeleton.index("right_hand")
    target = np.array([40.0, 70.0, 40.0])  # a place the right hand visits in the recording (hand raised)
    assert np.linalg.norm(dance_b.positions()[:, hand] - target, axis=-1).min() < 15
    plain = np.linalg.norm(plain_stream(model, dance_b, 120).positions[8:, hand] - target, axis=-1).mean()
    distance = {}
    for sca in (1.0, -1.0):
        engine = wb.Engine(model, dance_b)
        engine.set_reach("right_hand", target, png=20, sca=sca)
        distance[sca] = np.linalg.norm(engine.render(120).positions[8:, hand] - target, axis=-1).mean()
    assert distance[1.0] < 0.8 * plain < 0.8 * distance[-1.0], (distance, plain)


def test_two_joints_can_reach_at_once_with_orientation_control_on_a_third(model, dance_b):
    engine = wb.Engine(model, dance_b)
    engine.set_reach("right_hand", (-30, 40, 40), png=10, sca=0.8)
    engine.set_reach("left_hand", (30, 40, -40), png=10, sca=0.8)
    engine.set_orientation("neck", euler=(0, 30, 0))
    assert [r.name for r in engine.controls.reaches] == ["right_hand", "left_hand"]
    frames = engine.render(40)
    assert np.isfinite(frames.positions).all()
    engine.clear_reach("right_hand")
    assert [r.name for r in engine.controls.reaches] == ["left_hand"]


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda e: e.set_orientation("tail", euler=(0, 0, 0)), "no joint 'tail'"),
        (lambda e: e.set_orientation("right_hand", euler=(0, 0, 0)), "fixed site"),
        (lambda e: e.set_orientation("right_shoulder", euler=(0, 0, 0), enc=3, int=5), r"int \(5\) must not exceed enc \(3\)"),
        (lambda e: e.set_orientation("right_shoulder", euler=(0, 0, 0), order="XQZ"), "Euler sequence 'XQZ' not understood"),
        (lambda e: e.set_orientation("right_shoulder", euler=(0, float("nan"), 0)), "euler must be 3 finite numbers"),
        (lambda e: e.set_reach("right_hand", (0, float("inf"), 0)), "target .* must be 3 finite numbers"),
        (lambda e: e.set_reach("right_hand", (0, 0, 0), png=100_000), "png .* from 1 to"),
        (lambda e: e.set_reach("right_hand", (0, 0, 0), sca=3.5), "sca must be a number from -3.0 to 3.0"),
        (lambda e: e.set_playhead(start=50, stop=52), "playhead stop"),
        (lambda e: e.set_latent_offset([1, 2]), "latent offset must be 32 finite numbers"),
    ],
)
def test_bad_input_is_refused_and_the_engine_keeps_its_controls(model, dance_b, call, message):
    engine = wb.Engine(model, dance_b)
    engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=4, int=2)
    engine.step()
    before = engine.controls
    with pytest.raises(wb.ControlError, match=message):
        call(engine)
    assert engine.controls is before
    assert len(engine.step()) == 4


@pytest.mark.slow
def test_changes_from_another_thread_are_applied_whole(model, dance_b):
    engine = wb.Engine(model, dance_b)
    settings = [("right_shoulder", 3, 3), ("left_shoulder", 7, 0)]
    stop = threading.Event()

    def twiddle():
        k = 0
        while not stop.is_set():
            joint, enc, overwrite = settings[k % 2]
            engine.set_orientation(joint, euler=(0, 0, 10 * (k % 2)), enc=enc, int=overwrite)
            k += 1

    thread = threading.Thread(target=twiddle)
    thread.start()
    try:
        seen = set()
        for _ in range(150):
            c = engine.step().controls
            if c.orientation is not None:
                seen.add((c.orientation.name, c.enc, c.int))
    finally:
        stop.set()
        thread.join()
    assert seen <= set(settings) and len(seen) == 2, seen


def test_index_cache_is_reused_and_invalidated_by_model_or_recording(model, dance_b):
    first = wb.LatentIndex(model, dance_b, "right_hand")
    assert not first.from_cache and first.path.is_file()
    again = wb.LatentIndex(model, dance_b, "right_hand")
    assert again.from_cache and np.array_equal(again.encodings, first.encodings)
    assert not wb.LatentIndex(model, dance_b.mirrored(), "right_hand").from_cache
    weights = dict(model.weights)
    weights["encoder_lstm.weight_ih_l0"] = weights["encoder_lstm.weight_ih_l0"] + np.float32(0.01)
    changed = wb.Model(model.config, weights, model.skeleton)
    assert not wb.LatentIndex(changed, dance_b, "right_hand").from_cache
    assert len(first) == dance_b.n_frames - 7
    assert np.array_equal(again.drawn_error, first.drawn_error)
    assert np.array_equal(again.drawn_positions, first.drawn_positions)


def test_an_index_cached_without_what_the_model_draws_is_built_again(model, dance_b, tmp_path, monkeypatch):
    """A cache file written before the index kept its decodings' figures is rebuilt, not half read."""
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path))
    built = wb.LatentIndex(model, dance_b, "left_hand")
    np.savez(built.path, encodings=built.encodings, positions=built.positions)
    again = wb.LatentIndex(model, dance_b, "left_hand")
    assert not again.from_cache and np.allclose(again.drawn_error, built.drawn_error)
    assert wb.LatentIndex(model, dance_b, "left_hand").from_cache


def test_the_grip_takes_the_window_the_model_draws_best_with_the_hand_there(model, dance_b):
    """Worked out again here from the model's own decodings: of the windows nearest the target by the
    recorded hand, the one whose decoding lies nearest the recording, with its hand nearest the target."""
    index = wb.LatentIndex(model, dance_b, "right_hand", cache=False)
    recorded = windows(dance_b.rotations, model.config.seq_len)
    decoded = model.positions(model.decode(index.encodings))
    error = np.sqrt(((decoded - model.positions(recorded)) ** 2).sum(-1).mean(-1)).mean(-1)
    hand = decoded[:, :, index.point].mean(axis=1)
    rng = np.random.default_rng(3)
    chose_other = 0
    for k in rng.integers(len(index), size=10):
        target = index.positions[k] + rng.normal(scale=4.0, size=3)
        _, near = index.tree.query(target, k=index.GRIP_CANDIDATES)
        cost = index.LIMB_WEIGHT * np.linalg.norm(hand[near] - target, axis=1) + error[near]
        assert np.allclose(index.grip_encoding(target, 1), index.encodings[near[np.argmin(cost)]])
        assert np.allclose(index.grip_encoding(target, 3), index.encodings[near[np.argsort(cost)[:3]]].mean(0))
        chose_other += np.argmin(cost) != 0
    assert chose_other > 0  # not merely the nearest recorded window


def test_first_reaches_from_several_threads_build_the_index_once(model, dance_b, tmp_path):
    """Widgets, OSC and the sensor may all ask first; two engines may write the same cache file at once."""
    engines = [wb.Engine(model, dance_b), wb.Engine(model, dance_b)]
    start, errors, built = threading.Barrier(6), [], []

    def reach(engine):
        start.wait()
        try:
            engine.set_reach("left_hand", (0.0, 50.0, 0.0))
            built.append((engine, engine.index_for("left_hand")))
        except Exception as exc:
            errors.append(exc)

    threads = [threading.Thread(target=reach, args=(engines[k % 2],)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    for engine in engines:
        assert len({id(index) for e, index in built if e is engine}) == 1
    folder = tmp_path / "cache" / "index"
    assert [p.name for p in folder.iterdir()] == [built[0][1].path.name], "one cache file, no leftovers"


def test_playhead_range_increment_and_loop(model, dance_b):
    engine = wb.Engine(model, dance_b)
    engine.set_playhead(start=10, stop=40, increment=4, loop=True)
    heads = [engine.step().playhead for _ in range(10)]
    assert heads[:6] == [10, 14, 18, 22, 26, 30] and heads[6] == 11  # 34 > 32 = last window start: wraps
    engine.set_playhead(start=10, stop=40, increment=-3, loop=False)
    heads = [engine.step().playhead for _ in range(20)]
    assert heads[-1] == 10 and all(a >= b for a, b in zip(heads, heads[1:]))


def test_live_clock_runs_at_50_fps_on_its_own_thread(model, dance_b):
    engine = wb.Engine(model, dance_b)
    got = []
    engine.add_listener(lambda index, rot, pos: got.append((index, time.perf_counter())))
    switch = sys.getswitchinterval()
    engine.start()
    time.sleep(1.0)
    assert sys.getswitchinterval() == min(switch, LiveClock.SWITCH_S)  # a busy thread beside it hands over soon
    engine.stop()
    assert not engine.running and sys.getswitchinterval() == switch
    indices = [i for i, _ in got]
    assert indices == list(range(len(indices)))
    assert 40 <= len(indices) <= 56, len(indices)


def test_the_steps_lead_follows_how_long_the_steps_take():
    """A step begins twice its recent steps' 95th percentile (and 5 ms) before its first frame is due, within
    the clock's bounds; until enough steps are known, as early as ever (one frame still to go)."""
    from workbench.core.engine.live_clock import _Run

    least, most = LiveClock.LEAD_S
    run = _Run()
    assert run.lead() == most
    run.took.extend([0.030] * 4 + [0.001] * 96)
    assert run.lead() == least  # quick steps (the first few warming up): as late as the clock allows
    run.took.extend([0.008] * 50)
    assert run.lead() == pytest.approx(2 * 0.008 + 0.005)
    run.took.extend([0.030] * 10)
    assert run.lead() == most  # a machine busy elsewhere: as early as the old rule


def test_the_live_step_is_computed_shortly_before_its_frames_are_due(model, dance_b):
    """A control reaches the frames of the next step, so the later a step is computed the sooner the dancer
    answers: on a machine whose steps are quick, a step's first frame leaves well within 30 ms of the step's
    end (the old rule, a step when one frame was left, sent it about 40 ms after), and no frame is late."""
    engine = wb.Engine(model, dance_b)
    ended, sent = {}, {}
    engine.step_listeners.add(lambda frames, motion: ended.setdefault(frames.first, time.perf_counter()))
    engine.add_listener(lambda index, rotations, positions: sent.setdefault(index, time.perf_counter()))
    engine.start()
    try:
        assert wait_for(lambda: len(sent) > 100)
        late = engine.late_frames
        assert wait_for(lambda: len(sent) > 200)
        assert engine.late_frames - late <= 2
    finally:
        engine.stop()
    firsts = sorted(ended)[30:-2]  # once the lead knows the steps
    waits = [sent[f] - ended[f] for f in firsts if f in sent]
    assert len(waits) > 10 and np.median(waits) < 0.030, np.median(waits)


def test_a_frame_leaves_gripped_onto_the_target_of_the_moment_it_leaves(model, dance_a):
    """A step's frames wait up to a hop to leave; a gripping hand's target moved meanwhile (a camera moves it
    at every picture) is the one the frame's hand is put on (`Frames.as_it_leaves`), the rest of the body as
    the step made it; an unmoved target leaves the step's own frame."""
    engine = wb.Engine(model, dance_a)
    hand = dance_a.skeleton.index("right_hand")
    engine.set_reach("right_hand", (25, 30, 35))
    engine.render(40)  # the grip has taken hold
    frames = engine.step()
    assert frames.grips is not None
    rotations, positions = frames.as_it_leaves(2, engine.controls)
    assert np.shares_memory(rotations, frames.rotations) and np.shares_memory(positions, frames.positions)  # as made
    engine.set_reach("right_hand", (25, 30, 15))
    rotations, positions = frames.as_it_leaves(2, engine.controls)
    assert np.linalg.norm(frames.positions[2, hand] - (25, 30, 35)) < 1
    assert np.linalg.norm(positions[hand] - (25, 30, 15)) < 1
    legs = [dance_a.skeleton.index(j) for j in ("left_knee", "right_knee", "left_ankle", "right_ankle")]
    assert np.allclose(positions[legs], frames.positions[2, legs])


def test_a_moved_target_reaches_the_very_next_frames_that_leave(model, dance_a):
    """Live, the hand answers a moved target in the second frame that leaves after it is set (the first may
    have been gripped as it was set), not at the next step: the step's frames wait up to a hop."""
    engine = wb.Engine(model, dance_a)
    hand = dance_a.skeleton.index("right_hand")
    sides = np.array([(25.0, 30.0, 35.0), (25.0, 30.0, 15.0)])
    sent = []
    engine.add_listener(lambda index, rotations, positions: sent.append(positions[hand].copy()))
    engine.set_reach("right_hand", sides[0])
    engine.start()
    try:
        assert wait_for(lambda: len(sent) > 50)
        answered = []
        for k in range(1, 13):
            time.sleep(0.05 + 0.013 * k)  # at every point of a step
            engine.set_reach("right_hand", sides[k % 2])
            n = len(sent)  # frames to leave from now on: the second was gripped after the set
            assert wait_for(lambda: len(sent) >= n + 2)
            second = sent[n + 1]
            answered.append(np.linalg.norm(second - sides[k % 2]) < np.linalg.norm(second - sides[1 - k % 2]))
    finally:
        engine.stop()
    assert all(answered), answered


def test_latent_offset_and_random_walk_change_the_motion(model, dance_b):
    plain = plain_stream(model, dance_b, 40).positions
    engine = wb.Engine(model, dance_b, seed=1)
    engine.set_latent_offset(np.full(32, 0.5))
    moved = engine.render(40).positions
    engine.set_latent_offset(None)
    engine.set_random_walk(0.3)
    walked = engine.render(40).positions
    assert np.abs(moved - plain).mean() > 1 and np.isfinite(walked).all()


def test_switching_clips_keeps_the_stream_and_the_controls(model, dance_b):
    engine = wb.Engine(model, dance_b)
    engine.set_reach("right_hand", (40, 70, 40), png=10, sca=0.5)
    before = engine.render(20).rotations
    dance_a = wb.load_motion("deepmimic:dance_a")
    engine.set_motion(dance_a)
    after = engine.render(20)
    assert engine.controls.playhead.stop == dance_a.n_frames and after.playhead == 0
    assert len(engine.index_for("right_hand")) == dance_a.n_frames - 7
    step = np.degrees(quat_angle(after.rotations[0], before[-1])).max()
    assert step < 30, "the stream blends across the switch"
    with pytest.raises(wb.SkeletonError):
        engine.set_motion(wb.load_motion("/usr/share/assimp/models/BVH/01_01.bvh"))
    assert engine.motion is dance_a


def wait_for(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.02)
    return condition()


def test_a_failing_listener_is_reported_once_and_the_dancer_goes_on(model, dance_a, caplog):
    engine = wb.Engine(model, dance_a)
    seen = []

    class Broken:
        what = "a broken view"

        def on_frame(self, index, rotations, positions):
            seen.append(index)
            raise ValueError("zero-size array to reduction operation minimum")

    broken = Broken()
    engine.add_listener(broken.on_frame)
    with caplog.at_level(logging.ERROR, logger="workbench"):
        engine.start()
        try:
            assert wait_for(lambda: len(seen) > 40)
        finally:
            engine.stop()
    (problem,) = engine.problems.latest()
    assert problem.where == "a broken view" and "zero-size array" in problem.message and problem.count >= 40
    assert sum("a broken view failed" in r.getMessage() for r in caplog.records) == 1  # logged once, not 50 times a second
    assert seen == list(range(seen[0], seen[0] + len(seen)))  # every frame still reached every listener


def test_a_failing_step_holds_the_last_pose_and_the_clock_goes_on(model, dance_a, monkeypatch):
    engine = wb.Engine(model, dance_a)
    frames = []
    engine.add_listener(lambda index, rotations, positions: frames.append((index, positions.copy())))
    engine.start()
    try:
        assert wait_for(lambda: len(frames) > 20)
        broken = types.SimpleNamespace(encode=lambda x: (_ for _ in ()).throw(RuntimeError("the model broke")))
        monkeypatch.setattr(engine, "_codec", broken)
        broke = len(frames)
        assert wait_for(lambda: len(frames) > broke + 40)
        monkeypatch.undo()
        assert wait_for(lambda: engine.problems.recent(0.5) == [], timeout=3)
        mended = len(frames)
        assert wait_for(lambda: len(frames) > mended + 20)
    finally:
        engine.stop()
    indices = [i for i, _ in frames]
    assert indices == list(range(indices[0], indices[0] + len(indices)))  # no frame missing, none repeated
    (problem,) = engine.problems.latest()
    assert problem.where == "the dancer's step" and "the model broke" in problem.message
    held = [p for _, p in frames[broke + 10 : broke + 40]]
    assert all(np.array_equal(a, held[0]) for a in held)  # the pose was held while the step failed


def test_a_grip_failing_as_a_frame_leaves_sends_the_steps_own_frame(model, dance_a, monkeypatch):
    engine = wb.Engine(model, dance_a)
    hand = dance_a.skeleton.index("right_hand")
    sent = []
    engine.add_listener(lambda index, rotations, positions: sent.append((index, positions[hand].copy())))
    engine.set_reach("right_hand", (25, 30, 35))
    monkeypatch.setattr(wb.Frames, "as_it_leaves", lambda self, k, controls: 1 / 0)
    engine.start()
    try:
        assert wait_for(lambda: len(sent) > 60)
    finally:
        engine.stop()
    indices = [i for i, _ in sent]
    assert indices == list(range(indices[0], indices[0] + len(indices)))  # every frame left, on time or caught up
    assert np.linalg.norm(sent[-1][1] - (25, 30, 35)) < 1  # gripped by the step
    (problem,) = engine.problems.latest()
    assert problem.where == "the dancer's grip" and "ZeroDivisionError" in problem.message


def test_offline_rendering_and_the_live_clock_cannot_run_at_once(model, dance_a):
    """Two steppers would share the blender, the playhead and the random walk: the second is refused."""
    from workbench.core.errors import ClockError

    engine = wb.Engine(model, dance_a)
    engine.start()
    try:
        assert wait_for(lambda: engine.steps > 2)
        with pytest.raises(ClockError, match=r"stop it \(engine.stop\(\)\)"):
            engine.render(8)
    finally:
        engine.stop()
    assert len(engine.render(8)) == 8  # once stopped, offline rendering goes on from where the clock left it


def test_sca_goes_beyond_one_within_its_range(model, dance_a):
    """The paper's finding is about sca within ±1 against beyond: ±3 is accepted, more is refused by name."""
    engine = wb.Engine(model, dance_a)
    for sca in (-3.0, 2.5, 3.0):
        engine.set_reach("right_hand", (30, 40, 10), sca=sca)
        assert engine.controls.reaches[0].sca == sca
    with pytest.raises(wb.WorkbenchError, match="sca must be a number from -3.0 to 3.0, got -3.01"):
        engine.set_reach("right_hand", (30, 40, 10), sca=-3.01)
    assert engine.controls.reaches[0].sca == 3.0  # what was set stays


def test_a_step_longer_than_the_stop_never_runs_beside_the_next_start(model, dance_a, monkeypatch):
    """A step that outlives stop()'s 2 s join: the next start waits for it, so one stepper feeds the dancer
    (its frames follow on, none twice), and refuses while it would wait longer than STILL_RUNNING_S."""
    from workbench.core.errors import StillRunningError

    engine, slow, in_step = wb.Engine(model, dance_a), threading.Event(), threading.Event()
    step = engine.step

    def sometimes_slow():
        if slow.is_set():
            slow.clear()
            in_step.set()
            time.sleep(3.0)
        return step()

    monkeypatch.setattr(engine, "step", sometimes_slow)
    frames = []
    engine.add_listener(lambda index, rotations, positions: frames.append(index))
    engine.start()
    assert wait_for(lambda: len(frames) > 5)
    slow.set()
    assert in_step.wait(2.0)
    began = time.monotonic()
    engine.stop()
    assert not engine.running and [t.name for t in threading.enumerate()].count("workbench-stepper") == 1  # still in its step
    with pytest.raises(wb.ClockError):
        engine.render(8)  # an offline step beside the one under way
    monkeypatch.setattr(LiveClock, "STILL_RUNNING_S", 0.2)
    with pytest.raises(StillRunningError, match="has not ended"):
        engine.start()
    monkeypatch.setattr(LiveClock, "STILL_RUNNING_S", 10.0)
    engine.start()  # waits for the slow step to end
    try:
        assert time.monotonic() - began >= 2.9
        assert [t.name for t in threading.enumerate()].count("workbench-stepper") == 1
        stopped_at = len(frames)
        assert wait_for(lambda: len(frames) > stopped_at + 20)
    finally:
        engine.stop()
    assert all(a < b for a, b in zip(frames, frames[1:]))  # one stream: no frame twice (those queued at the stop are dropped)


def test_an_engine_let_go_of_after_its_clock_ran_is_collected(model, dance_a):
    """The clock hides what is loaded from the collector while it runs (gc.freeze); once it stops, an engine
    replaced (Workbench.play does it) can be collected again."""
    import gc
    import weakref

    engine = wb.Engine(model, dance_a)
    gone = weakref.ref(engine)
    engine.start()
    assert wait_for(lambda: gone().steps > 2)
    engine.stop()
    del engine
    gc.collect()
    assert gone() is None
