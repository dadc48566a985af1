import numpy as np
import pytest

import workbench as wb
from workbench.core.motion.bvh import read_bvh
from workbench.core.quat import quat_angle


def max_angle_deg(a, b):
    return np.degrees(quat_angle(a, b)).max()


@pytest.mark.parametrize(
    "name, joints, frames, fps", [("01_01.bvh", 31, 2752, 120), ("01_03.bvh", 31, 4511, 120), ("Boxing_Toes.bvh", 21, 3069, 100)]
)
def test_real_bvh_files(cmu_dir, name, joints, frames, fps):
    native = wb.load_motion(cmu_dir / name, fps=None)
    assert native.skeleton.n_joints == joints and native.n_frames == frames and round(native.fps) == fps
    at50 = wb.load_motion(cmu_dir / name)
    assert at50.fps == 50 and at50.n_frames == int((frames - 1) / fps * 50 + 1e-6) + 1
    height = np.ptp(native.positions(world=True)[0, :, 1])
    assert 140 < height < 200, f"{name}: a person's height in cm after the unit guess, got {height:.0f}"
    pos = native.positions()
    parents = np.array(native.skeleton.parents[1:])
    assert np.ptp(np.linalg.norm(pos[:, 1:] - pos[:, parents], axis=-1), axis=0).max() < 1e-9


def test_cmu_unit_is_recognised(cmu_dir):
    assert wb.load_motion(cmu_dir / "01_01.bvh").unit == "cmu"
    assert wb.load_motion(cmu_dir / "Boxing_Toes.bvh").unit == "cm"
    metres = wb.load_motion(cmu_dir / "01_01.bvh", unit="m")
    assert metres.skeleton.offsets[3, 1] == pytest.approx(-6.72613 * 100)


def test_round_trip_through_the_writer(tmp_path, cmu_dir, dance_a):
    for motion in (dance_a, wb.load_motion(cmu_dir / "01_01.bvh", fps=None)):
        path = tmp_path / "out.bvh"
        wb.save_bvh(motion, path)
        back = wb.load_motion(path, fps=None)
        assert back.skeleton.joint_names == motion.skeleton.joint_names
        assert np.abs(back.rotations - motion.rotations).max() < 1e-5
        assert np.allclose(back.root_positions, motion.root_positions, atol=1e-5)
        assert np.allclose(back.positions(), motion.positions(), atol=1e-4)
        assert back.fps == pytest.approx(motion.fps) and back.unit == "cm"


def test_written_files_are_accepted_by_an_independent_reader(tmp_path, dance_a):
    import bvhio

    path = tmp_path / "dance.bvh"
    wb.save_bvh(dance_a, path)
    other = bvhio.readAsBvh(str(path))
    assert other.FrameCount == dance_a.n_frames
    assert abs(other.FrameTime - 0.02) < 1e-9
    names = []
    stack = [other.Root]
    while stack:
        joint = stack.pop()
        names.append(joint.Name)
        stack.extend(reversed(joint.Children))
    assert names[: dance_a.skeleton.n_joints] == list(dance_a.skeleton.joint_names)


def make_bvh(orders, six_channels_everywhere=False, newline="\n", indent="\t"):
    """A three-joint chain with the given channel orders, every rotation a known random one."""
    rng = np.random.default_rng(3)
    frames = 5
    angles = rng.uniform(-170, 170, size=(frames, 3, 3))
    lines = ["HIERARCHY"]
    values = []
    for j, order in enumerate(orders):
        pad = indent * j
        lines += [pad + ("ROOT" if j == 0 else "JOINT") + f" j{j}", pad + "{", pad + indent + f"OFFSET 0 {10 * j} 0"]
        pos = j == 0 or six_channels_everywhere
        lines.append(
            pad
            + indent
            + f"CHANNELS {6 if pos else 3} "
            + ("Xposition Yposition Zposition " if pos else "")
            + " ".join(f"{a}rotation" for a in order)
        )
    lines += [indent * 3 + "End Site", indent * 3 + "{", indent * 4 + "OFFSET 0 5 0", indent * 3 + "}"]
    lines += [indent * j + "}" for j in reversed(range(3))]
    for t in range(frames):
        row = []
        for j in range(3):
            if j == 0 or six_channels_everywhere:
                row += [1.0 * t, 90.0, 0.0] if j == 0 else [0.0, 10.0 * j, 0.0]
            row += list(angles[t, j])
        values.append(" ".join(f"{v:.6f}" for v in row))
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"] + values
    return newline.join(lines) + newline, angles


@pytest.mark.parametrize("orders", [("ZXY", "ZYX", "XYZ"), ("XZY", "YXZ", "ZXY")])
@pytest.mark.parametrize("style", [dict(), dict(six_channels_everywhere=True), dict(newline="\r\n", indent="  ")])
def test_per_joint_channel_orders_and_layouts(tmp_path, orders, style):
    text, angles = make_bvh(orders, **style)
    path = tmp_path / "chain.bvh"
    path.write_bytes(text.encode())
    motion = read_motion(path)
    for j, order in enumerate(orders):
        expected = wb.quat.quat_from_euler(angles[:, j], order)
        assert max_angle_deg(motion.rotations[:, j], expected) < 1e-4
    assert motion.fps == pytest.approx(30, rel=1e-4)
    assert motion.skeleton.names == ("j0", "j1", "j2", "j2_end")
    assert np.allclose(motion.root_positions[:, 1], 90) and np.allclose(motion.skeleton.offsets[2], [0, 20, 0])
    # and back out and in again, keeping each joint's order
    wb.save_bvh(motion, tmp_path / "again.bvh")
    assert f"CHANNELS 3 {' '.join(a + 'rotation' for a in orders[1])}" in (tmp_path / "again.bvh").read_text()
    assert max_angle_deg(read_motion(tmp_path / "again.bvh").rotations, motion.rotations) < 1e-4


def read_motion(path):
    """The reader alone: a three-joint chain is no body to find roles in (load_motion refuses it)."""
    data = read_bvh(path)
    return wb.Motion(data["skeleton"], data["rotations"], data["root_positions"], data["fps"])


def bad_file(tmp_path, cmu_dir, edit):
    lines = (cmu_dir / "01_01.bvh").read_text().splitlines()
    edit(lines)
    path = tmp_path / "bad.bvh"
    path.write_text("\n".join(lines) + "\n")
    return path


MOTION_LINE = 185  # 1-based line of "MOTION" in 01_01.bvh; frames start at line 188


def set_value(lines, index, word):
    tokens = lines[index].split()
    tokens[3] = word
    lines[index] = " ".join(tokens)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda lines: lines.clear(), "file is empty"),
        (
            lambda lines: lines.__delitem__(slice(MOTION_LINE + 2 + 500, None)),
            "truncated MOTION block: 'Frames:' says 2752, the file has 500",
        ),
        (
            lambda lines: lines.__setitem__(199, lines[199] + " 1.5"),
            r"line 200: frame line has 97 values, the hierarchy has 96 channels",
        ),
        (lambda lines: set_value(lines, 204, "zero"), r"line 205: frame value 'zero' is not a number"),
        (lambda lines: set_value(lines, 209, "nan"), r"line 210: frame values must be finite"),
        (lambda lines: set_value(lines, 209, "-inf"), r"line 210: frame values must be finite"),
        (
            lambda lines: lines.__setitem__(4, lines[4].replace("Zrotation", "Wrotation")),
            r"line 5: unknown channel 'Wrotation' on 'Hips'",
        ),
        (lambda lines: lines.__setitem__(MOTION_LINE, "Frames: many"), r"'Frames:' must be followed by a number"),
        (lambda lines: lines.__setitem__(MOTION_LINE + 1, "Frame Time: 0"), r"'Frame Time:' must be a positive number"),
        (lambda lines: lines.__setitem__(3, "\tOFFSET 0 x 0"), r"line 4: OFFSET of 'Hips' must be a number, found 'x'"),
        (lambda lines: lines.__delitem__(slice(MOTION_LINE - 1, None)), "no MOTION block"),
        (lambda lines: lines.__delitem__(MOTION_LINE - 2), "hierarchy ends early"),
    ],
)
def test_bad_bvh_files_name_file_line_and_fault(tmp_path, cmu_dir, edit, message):
    path = bad_file(tmp_path, cmu_dir, edit)
    with pytest.raises(wb.MotionFileError, match=message) as err:
        wb.load_motion(path)
    assert str(err.value).startswith(str(path))


def test_unknown_unit_is_named(cmu_dir):
    with pytest.raises(wb.MotionFileError, match="unit 'furlong' not known"):
        wb.load_motion(cmu_dir / "01_01.bvh", unit="furlong")


def test_two_joints_of_one_name_are_refused_by_name(tmp_path, dance_a):
    """Found by the fuzzer: a duplicated joint used to end in a bare ValueError."""
    path = tmp_path / "twice.bvh"
    wb.save_bvh(dance_a, path)
    path.write_text(path.read_text().replace("JOINT left_elbow", "JOINT right_elbow"))
    with pytest.raises(wb.MotionFileError, match="twice.bvh.*'right_elbow'"):
        wb.load_motion(path)
