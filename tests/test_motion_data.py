import json

import numpy as np
import pytest

import workbench as wb
from workbench.core.motion import deepmimic


def bone_lengths(motion):
    pos = motion.positions()
    parents = np.array(motion.skeleton.parents[1:])
    return np.linalg.norm(pos[:, 1:] - pos[:, parents], axis=-1)


def test_every_bundled_clip_loads_at_50_fps_with_rigid_bones(pybullet_clips):
    clips = deepmimic.bundled_clips()
    assert {"dance_a", "dance_b", "walk", "walker/turn_left0"} <= set(clips) and len(clips) == 20
    total = 0.0
    for name in clips:
        motion = wb.load_motion(f"deepmimic:{name}")
        assert motion.fps == 50 and motion.rotations.shape[1:] == (13, 4)
        lengths = bone_lengths(motion)
        assert np.ptp(lengths, axis=0).max() < 1e-9, name
        assert np.allclose(np.linalg.norm(motion.rotations, axis=-1), 1)
        assert ((motion.rotations[1:] * motion.rotations[:-1]).sum(-1) >= 0).all(), "sign-continuous"
        total += motion.duration
    assert 36 < total < 42  # about 40 s in all


def test_dance_clips_durations_and_reach(dance_a):
    dance_b = wb.load_motion("deepmimic:dance_b")
    assert abs(dance_a.duration - 1.6) < 0.03 and abs(dance_b.duration - 2.52) < 0.03
    for motion in (dance_a, dance_b):
        pos = motion.positions()
        skel = motion.skeleton
        hand, shoulder = pos[:, skel.index("right_hand")], pos[:, skel.index("right_shoulder")]
        arm = 27.4788 + 25.8947  # upper arm + forearm, cm
        assert np.linalg.norm(hand - shoulder, axis=-1).max() <= arm + 1e-6
        assert np.linalg.norm(hand - shoulder, axis=-1).min() > 5
        assert 70 < motion.root_positions[:, 1].mean() < 95  # the pelvis about 88 cm up


def test_resampling_is_by_time_not_frame_index():
    native = wb.load_motion("deepmimic:dance_a", fps=None)
    assert native.n_frames == 98 and round(native.fps) == 60
    at50 = wb.load_motion("deepmimic:dance_a")
    assert at50.n_frames == int(native.duration * 50) + 1
    # frame k at 50 fps is the native motion at time k/50: every 5th (0.1 s) lands on every 6th native
    # frame (the file's frame time is 0.016666 s, 4 µs short of 1/60, hence the tolerance)
    assert np.allclose(at50.rotations[::5], native.rotations[::6][: len(at50.rotations[::5])], atol=1e-3)
    assert not np.allclose(at50.rotations[::5], native.rotations[::5][: len(at50.rotations[::5])], atol=1e-2)
    # in between, SLERP: the angle to either neighbour adds up to the angle between them
    mid = at50.rotations[1]  # t = 0.02 s, between native frames 1 (0.0167 s) and 2 (0.033 s)
    a, b = native.rotations[1], native.rotations[2]
    assert np.allclose(wb.quat.quat_angle(a, mid) + wb.quat.quat_angle(mid, b), wb.quat.quat_angle(a, b), atol=1e-6)


def test_irregular_frame_times_are_honoured(tmp_path, pybullet_clips):
    frames = json.loads(pybullet_clips["dance_a"].read_text().rstrip("\0"))["Frames"][:3]
    frames[0][0], frames[1][0] = 0.1, 0.02  # a long first step, a short second one
    path = tmp_path / "uneven.txt"
    path.write_text(json.dumps({"Loop": "none", "Frames": frames}))
    motion = wb.load_motion(path)
    assert motion.n_frames == 7  # 0 .. 0.12 s
    assert np.allclose(motion.root_positions[5], np.array(frames[1][1:4]) * 100)  # t = 0.1 s is frame 1


def write_clip(tmp_path, mutate, clips):
    data = json.loads(clips["dance_a"].read_text().rstrip("\0"))
    mutate(data)
    path = tmp_path / "bad.txt"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["Frames"][3].pop(), r"'Frames'\[3\] must hold 44 numbers, found 43"),
        (lambda d: d["Frames"][5].__setitem__(9, "x"), r"'Frames'\[5\] holds a value that is not a number"),
        (
            lambda d: d["Frames"][2].__setitem__(slice(4, 8), [0, 0, 0, 0]),
            r"'Frames'\[2\]: the quaternion of 'root' has zero length",
        ),
        (lambda d: d.__setitem__("Frames", []), "non-empty list 'Frames'"),
        (lambda d: d["Frames"][1].__setitem__(0, -0.1), r"'Frames'\[1\]: the time to the next frame must be positive"),
    ],
)
def test_bad_deepmimic_files_name_the_fault(tmp_path, mutate, message, pybullet_clips):
    path = write_clip(tmp_path, mutate, pybullet_clips)
    with pytest.raises(wb.MotionFileError, match=message) as err:
        wb.load_motion(path)
    assert str(path) in str(err.value)


def test_nan_and_broken_json(tmp_path, pybullet_clips):
    path = tmp_path / "nan.txt"
    text = pybullet_clips["dance_a"].read_text()
    path.write_text(text.replace("0.8412404400", "NaN", 1))
    with pytest.raises(wb.MotionFileError, match=r"'Frames'\[0\] holds NaN"):
        wb.load_motion(path)
    path.write_text(text[: len(text) // 2])
    with pytest.raises(wb.MotionFileError, match="not DeepMimic JSON"):
        wb.load_motion(path)
    path.write_text("")
    with pytest.raises(wb.MotionFileError, match="not DeepMimic JSON"):
        wb.load_motion(path)


def test_the_shipped_dance_is_pybullets_converted(tmp_path, pybullet_clips):
    """`puppeteer convert-clips` writes again what the workbench carries, value for value, and the dance
    plays from it exactly as from pybullet's own files."""
    written = deepmimic.write_dance_file(tmp_path / "dance.npz")
    with np.load(written) as new, np.load(deepmimic.DANCE_FILE) as shipped:
        assert sorted(new.files) == sorted(shipped.files)
        for key in shipped.files:
            assert new[key].dtype == shipped[key].dtype and np.array_equal(new[key], shipped[key]), key
    for name in deepmimic.DANCE_CLIPS:
        for fps in (50, None):
            carried, original = wb.load_motion(f"deepmimic:{name}", fps=fps), wb.load_motion(pybullet_clips[name], fps=fps)
            assert np.array_equal(carried.rotations, original.rotations) and np.array_equal(
                carried.root_positions, original.root_positions
            )
            assert carried.skeleton.names == original.skeleton.names and np.array_equal(
                carried.skeleton.offsets, original.skeleton.offsets
            )
            assert carried.skeleton.aliases == original.skeleton.aliases and carried.source_fps == original.source_fps


def test_the_dance_plays_without_pybullet(monkeypatch):
    monkeypatch.setattr(deepmimic, "pybullet_data_path", lambda: None)
    assert deepmimic.bundled_clips() == ["dance_a", "dance_b"]
    assert wb.load_motion("deepmimic:dance_b").n_frames == 127
    for source in ("deepmimic:walk", "deepmimic:all"):
        with pytest.raises(wb.NotInstalledError) as err:
            wb.load_motion(source) if source != "deepmimic:all" else deepmimic.expand_all([source])
        message = str(err.value)
        assert source in message and "pip install 'puppeteering-workbench[clips]'" in message and "\n" not in message


@pytest.mark.parametrize("damage, says", [(None, "missing"), (b"", "damaged"), (b"PK\x03\x04 not a zip", "damaged")])
def test_a_missing_or_damaged_dance_file_says_how_to_restore_it(tmp_path, monkeypatch, damage, says):
    path = tmp_path / "deepmimic_dance.npz"
    if damage is not None:
        path.write_bytes(damage)
    monkeypatch.setattr(deepmimic, "DANCE_FILE", path)
    with pytest.raises(wb.MotionFileError) as err:
        wb.load_motion("deepmimic:dance_a")
    assert str(path) in str(err.value) and says in str(err.value) and "puppeteer convert-clips" in str(err.value)


def test_a_dance_file_of_another_kind_is_refused(tmp_path, monkeypatch):
    path = tmp_path / "other.npz"
    np.savez(path, format=np.array("something else"))
    monkeypatch.setattr(deepmimic, "DANCE_FILE", path)
    with pytest.raises(wb.MotionFileError, match="damaged.*not a file of 'workbench DeepMimic clips 1'"):
        wb.load_motion("deepmimic:dance_b")


def test_unknown_sources_are_clear(tmp_path, pybullet_clips):
    with pytest.raises(wb.MotionFileError, match="no bundled clip.*deepmimic:dance_a"):
        wb.load_motion("deepmimic:tango")
    with pytest.raises(wb.MotionFileError, match="no such file"):
        wb.load_motion(tmp_path / "missing.bvh")
    (tmp_path / "pose.fbx").write_text("x")
    with pytest.raises(wb.MotionFileError, match="unknown motion format '.fbx'"):
        wb.load_motion(tmp_path / "pose.fbx")
