import os

import numpy as np
import pytest

import workbench as wb
from workbench.core.motion.skeleton import Skeleton


def test_deepmimic_fk_matches_pybullet(dance_a, pybullet_clips):
    """Our FK against pybullet's own, on the URDF the clips were made for."""
    import pybullet as p
    import pybullet_data

    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(
            os.path.join(pybullet_data.getDataPath(), "humanoid/humanoid.urdf"), globalScaling=0.25, physicsClientId=client
        )
        skel = dance_a.skeleton
        world = dance_a.positions(world=True)
        worst = 0.0
        for t in range(0, dance_a.n_frames, 7):
            r = dance_a.rotations[t]
            xyzw = lambda q: [q[1], q[2], q[3], q[0]]  # noqa: E731
            p.resetBasePositionAndOrientation(
                body, (dance_a.root_positions[t] / 100).tolist(), xyzw(r[0]), physicsClientId=client
            )
            for j in range(p.getNumJoints(body, physicsClientId=client)):
                name, kind = (
                    p.getJointInfo(body, j, physicsClientId=client)[1].decode(),
                    p.getJointInfo(body, j, physicsClientId=client)[2],
                )
                if kind == p.JOINT_SPHERICAL:
                    p.resetJointStateMultiDof(body, j, xyzw(r[skel.index(name)]), physicsClientId=client)
                elif kind == p.JOINT_REVOLUTE:
                    q = r[skel.index(name)]
                    p.resetJointState(body, j, 2 * np.arctan2(q[3], q[0]), physicsClientId=client)
            for j in range(1, p.getNumJoints(body, physicsClientId=client)):
                name = p.getJointInfo(body, j, physicsClientId=client)[1].decode()
                link = np.array(p.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=client)[4]) * 100
                worst = max(worst, np.abs(link - world[t, skel.index(name)]).max())
        assert worst < 1e-3  # cm; pybullet computes in float32
    finally:
        p.disconnect(client)


def test_fk_rest_pose_is_cumulative_offsets():
    skel = Skeleton(("a", "b", "c", "tip"), (-1, 0, 1, 2), np.array([[0, 0, 0], [0, 10, 0], [5, 0, 0], [0, 0, 2.0]]), 3)
    pos = wb.forward_kinematics(np.tile([1.0, 0, 0, 0], (4, 3, 1)), skel.offsets, skel.parents)
    assert pos.shape == (4, 4, 3)
    assert np.allclose(pos[2], [[0, 0, 0], [0, 10, 0], [5, 10, 0], [5, 10, 2]])


def test_common_names_for_real_skeletons(dance_a, cmu_dir):
    assert {n: dance_a.skeleton.aliases[n] for n in ("right_hand", "right_shoulder", "head")} == {
        "right_hand": "right_wrist",
        "right_shoulder": "right_shoulder",
        "head": "neck_end",
    }
    cmu = wb.load_motion(cmu_dir / "01_01.bvh").skeleton
    assert cmu.aliases["right_shoulder"] == "RightArm" and cmu.aliases["left_foot"] == "LeftFoot"
    boxing = wb.load_motion(cmu_dir / "Boxing_Toes.bvh").skeleton
    assert boxing.aliases["right_hand"] == "RightWrist"
    assert set(wb.COMMON_NAMES) <= set(cmu.aliases) and set(wb.COMMON_NAMES) <= set(dance_a.skeleton.aliases)


def test_unknown_joint_lists_the_joints(dance_a):
    with pytest.raises(wb.SkeletonError, match="no joint 'tail'.*right_elbow"):
        dance_a.skeleton.index("tail")
    with pytest.raises(wb.SkeletonError, match="fixed site"):
        dance_a.skeleton.index("right_hand", joint_only=True)


def test_mirroring_reflects_positions_exactly():
    motion = wb.load_motion("deepmimic:dance_b")
    mirrored = motion.mirrored()
    perm = motion.skeleton.mirror_pairs()
    reflect = np.array([1.0, 1.0, -1.0])  # +Z is the dancer's right
    assert motion.skeleton.lateral_axis() == 2
    assert np.allclose(mirrored.positions(world=True)[:, perm], motion.positions(world=True) * reflect, atol=1e-9)
    assert np.allclose(mirrored.mirrored().rotations, motion.rotations)
