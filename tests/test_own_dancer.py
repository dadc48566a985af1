"""The "your own dancer" panel on real files: the CMU recording written as a Unity exporter would (other
names, inches, Z up), its roles changed, bad files refused with their names, training through the real
`puppeteer train` process (quick, cancelled and resumed, killed), and Play swapping the workbench's
skeleton."""

import json
import os
import signal
import time
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest
from test_roles import renamed

import workbench as wb
from workbench.core.motion.bvh import write_bvh
from workbench.widgets.own_dancer import QUICK_EPOCHS, OwnDancerPanel, curves_svg, skeleton_svg


def wait_for(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.05)
    return condition()


@pytest.fixture(scope="module")
def unity_file(tmp_path_factory, cmu_dir):
    """12 s of the CMU recording as a Unity exporter writes it: `UpperArm_R` names, inches, Z up."""
    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    cmu = replace(cmu, rotations=cmu.rotations[:600], root_positions=cmu.root_positions[:600])
    names = renamed(cmu, "unity")
    path = tmp_path_factory.mktemp("unity") / "Tänzerin – My Dance.bvh"  # spaces and letters beyond ASCII, as people name files
    wb.save_bvh(cmu, path, names=names, unit="inch", up="+Z")
    return path, cmu, names


def upload(panel, name, content: bytes):
    panel.upload.value = (
        {
            "name": name,
            "type": "",
            "size": len(content),
            "content": memoryview(content),
            "last_modified": datetime.now(timezone.utc),
        },
    )


def test_an_uploaded_file_shows_its_roles_unit_up_axis_height_and_still(unity_file):
    path, cmu, names = unity_file
    panel = OwnDancerPanel()
    try:
        upload(panel, path.name, path.read_bytes())
        assert panel.status.value == "" and panel.motion is not None
        m = panel.motion
        assert (m.unit, m.up) == ("inch", "+Z") and m.skeleton.n_joints == cmu.skeleton.n_joints
        assert m.roles.joints["right_hand"] == names[cmu.roles.joints["right_hand"]]
        height = wb.core.motion.roles.body_height(cmu.skeleton)
        assert f"height <b>{height:.0f} cm</b>" in panel.summary.value and "unit <b>inch</b>" in panel.summary.value
        assert "600 frames at 50 fps" in panel.summary.value and "up <b>+Z</b>" in panel.summary.value
        rows = {row.children[0].value: row.children[1] for row in panel.table.children}
        assert rows["right hand"].value == names[cmu.roles.joints["right_hand"]] and "left knee" in rows
        svg = panel.still.value
        assert svg.count("<line") == len(cmu.skeleton.names) - 1 and svg.count("<circle") == len(m.roles.joints)
        assert "<title>right hand: " + names[cmu.roles.joints["right_hand"]] in svg
    finally:
        panel.close()


def test_a_still_is_seen_from_the_front_the_dancers_right_on_the_left(dance_a):
    svg = skeleton_svg(dance_a, frame=0)
    x = {t.split("<title>")[1].split(":")[0]: float(t.split("cx='")[1].split("'")[0]) for t in svg.split("<circle")[1:]}
    assert x["right shoulder"] < x["left shoulder"] and x["right knee"] < x["left knee"] and x["right hip"] < x["left hip"]


def test_a_wrong_role_is_changed_from_its_dropdown_and_a_joint_that_is_not_there_is_refused(unity_file):
    path, cmu, names = unity_file
    panel = OwnDancerPanel()
    try:
        assert panel.load(path)
        hand = panel.motion.roles.joints["right_hand"]
        skeleton = panel.motion.skeleton
        finger = skeleton.names[skeleton.parents.index(skeleton.names.index(hand))]  # a joint of the hand, say
        row = next(r for r in panel.table.children if r.children[0].value == "right hand")
        row.children[1].value = finger  # a person picks another joint
        assert panel.motion.roles.joints["right_hand"] == finger and panel.motion.roles.how["right_hand"] == "role file"
        assert panel.roles == {"right_hand": finger} and panel.motion.skeleton.aliases["right_hand"] == finger
        assert not panel.set_role("left_hand", "Hand_X")
        assert "Hand_X" in panel.status.value and "My Dance.bvh" in panel.status.value and "does not have" in panel.status.value
        assert panel.roles == {"right_hand": finger} and panel.motion.roles.joints["right_hand"] == finger  # kept
        row = next(r for r in panel.table.children if r.children[0].value == "left hand")
        assert row.children[1].value != "Hand_X"
        assert panel.set_role("right_hand", hand) and panel.status.value == ""
    finally:
        panel.close()


def test_a_unit_chosen_by_hand_reads_the_file_again(unity_file):
    path, cmu, _ = unity_file
    panel = OwnDancerPanel()
    try:
        panel.load(path)
        panel.unit.value = "cm"
        assert panel.motion.unit == "cm"
        tall = wb.core.motion.roles.body_height(panel.motion.skeleton)
        assert tall == pytest.approx(wb.core.motion.roles.body_height(cmu.skeleton) / 2.54, rel=1e-6)
    finally:
        panel.close()


def test_bad_files_are_said_by_name_and_what_was_read_is_kept(tmp_path, unity_file):
    path, _, _ = unity_file
    panel = OwnDancerPanel()
    try:
        panel.load(path)
        upload(panel, "notes.txt", b"my dance, take 3")
        assert "notes.txt is not a BVH file" in panel.status.value and "export your motion capture as BVH" in panel.status.value
        upload(panel, "fake.bvh", b"<html>a web page saved as .bvh</html>")
        assert "fake.bvh is not a BVH file" in panel.status.value
        upload(panel, "cut.bvh", path.read_bytes()[:3000])  # the hierarchy cut off in the middle
        assert "cut.bvh" in panel.status.value and "My Dance.bvh is still the one read" in panel.status.value
        prop = wb.Skeleton(
            ("handle", "shaft", "tip", "tip_end"), (-1, 0, 1, 2), np.array([[0, 0, 0], [0, 10, 0], [0, 30, 0], [0, 5, 0.0]]), 3
        )
        write_bvh(tmp_path / "prop.bvh", prop, np.tile([1.0, 0, 0, 0], (5, 3, 1)), np.zeros((5, 3)), 30)
        upload(panel, "prop.bvh", (tmp_path / "prop.bvh").read_bytes())
        assert "prop.bvh: not humanoid enough" in panel.status.value and "role file" in panel.status.value
        panel.file.value = str(tmp_path / "nowhere.bvh")
        panel.read.click()
        assert "nowhere.bvh: no such file" in panel.status.value
        assert panel.path == path and panel.motion.source == str(path) and len(panel.table.children) > 10
    finally:
        panel.close()


def test_without_pytorch_train_says_so_before_the_upload_and_beside_itself(unity_file, monkeypatch):
    import workbench.widgets.own_dancer as own_dancer

    def missing(what, load=True):
        raise wb.NotInstalledError(what, "PyTorch", "train")

    monkeypatch.setattr(own_dancer, "require_torch", missing)
    path, _, _ = unity_file
    panel = OwnDancerPanel()
    try:
        assert panel.summary.value.startswith("Training needs PyTorch")
        assert "pip install &#x27;puppeteering-workbench[train]&#x27;" in panel.needs.value
        row = next(c for c in panel.children if panel.train_button in getattr(c, "children", ()))
        assert panel.needs in row.children  # beside the button, where it is pressed
        upload(panel, path.name, path.read_bytes())
        assert panel.motion is not None and panel.train_button.disabled  # read and shown, but Train stays off
        assert panel.upload.description == f"upload a BVH · {path.name}"  # the file it took
        panel.train()
        assert panel.run is None and "needs PyTorch" in panel.needs.value
    finally:
        panel.close()


@pytest.mark.slow
@pytest.mark.train
def test_quick_training_runs_in_its_own_process_and_play_swaps_the_workbenchs_skeleton(unity_file):
    path, cmu, names = unity_file
    bench = wb.Workbench()
    panel = bench.own_dancer
    old = bench.engine
    try:
        assert panel.load(path)
        panel.length.value = "quick"
        panel.train()
        assert panel.run.process.pid != os.getpid() and os.getpriority(os.PRIO_PROCESS, panel.run.process.pid) > os.nice(0)
        if hasattr(os, "sched_getscheduler"):  # Linux: only what the live chain leaves idle
            assert os.sched_getscheduler(panel.run.process.pid) == os.SCHED_IDLE
        assert os.getsid(panel.run.process.pid) != os.getsid(0)  # a session of its own: a group of its own
        group = Path(f"/proc/{panel.run.process.pid}/autogroup")
        if group.is_file():  # a kernel that groups sessions: the training's group at the lowest priority too
            assert group.read_text().split()[-1] == "19", group.read_text()
        assert panel.cancel_button.disabled is False and panel.train_button.disabled
        assert bench.engine.running  # the dancer goes on while it trains
        assert panel.wait(120) == "done", panel.status.value
        trained = len(panel.run.history)  # all of them, or fewer where the validation error stopped improving
        assert panel.run.plan["max_epochs"] == QUICK_EPOCHS and QUICK_EPOCHS / 2 < trained <= QUICK_EPOCHS
        assert "the model is in" in panel.progress.value
        assert "<polyline" in panel.curves.value and "validation error (cm)" in panel.curves.value
        words = panel.result.value
        assert f"Trained {trained} epochs" in words and " cm from where the recording has them" in words and "°" in words
        assert "A quick try is not played under the controls" in words, words  # the measure is left out
        card = json.loads((panel.run.out / "card.json").read_text())
        assert "engine" not in card and "--no-measure-alignment" in card["command"]
        assert panel.play_button.layout.display == "flex"
        panel.play_button.click()
        assert bench.engine is not old and not old.running and bench.engine.running
        assert bench.engine.motion.skeleton.names == tuple(names[n] for n in cmu.skeleton.names)
        assert bench.view.n_points == len(cmu.skeleton.names) and bench.instrument.skeleton is bench.engine.motion.skeleton
        assert bench.own_dancer is panel and panel in bench._panels.children and "Playing it now" in panel.result.value
        frames = []
        bench.engine.add_listener(lambda i, r, p: frames.append(p.shape))
        assert wait_for(lambda: len(frames) > 10, 10) and frames[-1] == (len(cmu.skeleton.names), 3)
    finally:
        bench.close()
    assert not bench.engine.running


@pytest.mark.slow
@pytest.mark.train
def test_cancel_keeps_the_checkpoint_and_train_resumes_from_it(unity_file):
    path, _, _ = unity_file
    panel = OwnDancerPanel()
    try:
        panel.load(path)  # as long as the data needs: far longer than this test waits
        panel.train()
        assert wait_for(lambda: panel.run.history, 60), open(panel.run.log_path).read()
        panel.refresh()
        assert "of " + str(panel.run.plan["max_epochs"]) in panel.progress.value and "left at most" in panel.progress.value
        panel.cancel()
        run, epoch = panel.run, panel.run.epoch
        assert run.state == "cancelled" and run.process.poll() is not None and (run.out / "checkpoint.pt").is_file()
        assert f"cancelled at epoch {epoch}" in panel.progress.value and "Train resumes from it" in panel.progress.value
        assert not panel.train_button.disabled and panel.cancel_button.disabled
        panel.train()
        assert panel.run.out == run.out
        assert wait_for(lambda: panel.run.plan is not None, 60)
        assert panel.run.plan["epoch"] >= epoch and len(panel.run.plan["history"]) == panel.run.plan["epoch"]
        panel.cancel()
    finally:
        panel.close()


@pytest.mark.slow
@pytest.mark.train
def test_a_file_too_short_and_a_process_that_dies_are_said_and_nothing_is_lost(tmp_path, unity_file):
    path, _, _ = unity_file
    short = tmp_path / "short.bvh"
    motion = wb.load_motion(path)
    wb.save_bvh(replace(motion, rotations=motion.rotations[:30], root_positions=motion.root_positions[:30]), short)
    panel = OwnDancerPanel()
    try:
        assert panel.load(short)
        panel.train()
        assert panel.wait(60) == "failed"
        assert "Training on short.bvh failed" in panel.status.value and "too short to train on" in panel.status.value
        assert "give at least" in panel.status.value and "Press Train to start again" in panel.status.value
        assert panel.motion.source == str(short) and not panel.train_button.disabled

        assert panel.load(path)
        panel.train()
        assert wait_for(lambda: panel.run.history, 60)
        os.kill(panel.run.process.pid, signal.SIGKILL)
        assert panel.wait(30) == "failed"
        assert "stopped by SIGKILL" in panel.status.value and "Train resumes from it" in panel.status.value
        assert panel.motion.source == str(path)
    finally:
        panel.close()


def test_the_curves_follow_the_epochs_each_on_its_own_scale():
    history = [{"epoch": e, "position": 10.0 / e, "val_position_cm": 20.0 / e} for e in range(1, 5)]
    svg = curves_svg(history, 10)
    assert svg.count("<polyline") == 2 and "epoch (of 10)" in svg and "validation error (cm): 5" in svg
