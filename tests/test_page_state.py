"""What the workshop page promises, headless: nothing freezes the dancer, every panel shows the state it
edits whoever set it, plain words, and widget updates made on other threads reach the kernel's thread."""

import asyncio
import logging
import threading
import time

import numpy as np
import pytest

import workbench as wb
from workbench.widgets import InstrumentControls, JointSelector, ReachControls
from workbench.widgets.common import KernelThread
from workbench.widgets.problem_line import ProblemLine


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def model():
    return wb.load_model()


@pytest.fixture
def engine(model, dance_a):
    return wb.Engine(model, dance_a)


def wait_for(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.02)
    return condition()


def test_no_exciting_joint_is_silence_not_a_failure(dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    instrument.render(np.zeros((2, len(dance_a.skeleton.names), 3)))
    instrument.set_joints(())
    audio = instrument.render(np.zeros((4, len(dance_a.skeleton.names), 3)))
    assert audio.shape == (4 * 960, 2) and np.isfinite(audio).all()
    assert instrument.exciter.strengths(np.zeros((0, 3))).shape == (instrument.bank.n_filters,)
    view = wb.widgets.DancerView(wb.Engine(wb.load_model(), dance_a), instrument)
    frames = view.engine.step()
    assert view.pack(0, frames.rotations[0], frames.positions[0])  # the view packs a frame with nothing lit


def test_a_failing_listener_is_reported_once_and_the_dancer_goes_on(engine, caplog):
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


def test_a_failing_step_holds_the_last_pose_and_the_clock_goes_on(engine, monkeypatch):
    frames = []
    engine.add_listener(lambda index, rotations, positions: frames.append((index, positions.copy())))
    engine.start()
    try:
        assert wait_for(lambda: len(frames) > 20)
        monkeypatch.setattr(engine, "_latent", lambda c, window: (_ for _ in ()).throw(RuntimeError("the model broke")))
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
    worker = threading.Thread(target=lambda: (instrument.set_parameter("t60", 4.0), instrument.set_kind("noise"),
                                              instrument.set_joints(["head"])))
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
        worker = threading.Thread(target=lambda: [here.call_latest("show", lambda v: ran.append((v, threading.get_ident())), v)
                                                  for v in range(100)])
        worker.start()
        worker.join()
        for _ in range(5):
            await asyncio.sleep(0.01)
        return ran

    ran = asyncio.run(kernel())
    assert ran[-1][0] == 99 and len(ran) < 100  # the newest value shown; the ones it replaced were skipped
    assert {thread for _, thread in ran} == {threading.get_ident()}  # all on the loop's thread
