"""Roles from the body, names as hints; units and up axes from the recording.

Real motion (the CMU file, a bundled dance) is written by the project's own writer the way other
exporters write it: eight naming conventions, other units, other up axes, shuffled channel orders, six
channels on every joint; each file must give the same roles and the same positions in cm."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest

import workbench as wb
from workbench.core.instrument import REFERENCE_HEIGHT_CM
from workbench.core.motion.bvh import write_bvh
from workbench.core.motion.roles import body_height, side_and_key
from workbench.core.quat import quat_conj, quat_mul, quat_rotate

#: each convention: how a side's part is named, the side's part words, and the centre's names
CONVENTIONS = {
    "unity": (
        lambda side, word: f"{word}_{side[0].upper()}",
        dict(
            clavicle="Shoulder",
            shoulder="UpperArm",
            elbow="LowerArm",
            hand="Hand",
            hip="UpperLeg",
            knee="LowerLeg",
            foot="Foot",
            toes="Toes",
        ),
        dict(root="Hips", spine="Spine", chest="Chest", neck="Neck", head="Head"),
    ),
    "blender": (
        lambda side, word: f"{word}.{side[0].upper()}",
        dict(
            clavicle="shoulder",
            shoulder="upper_arm",
            elbow="forearm",
            hand="hand",
            hip="thigh",
            knee="shin",
            foot="foot",
            toes="toe",
        ),
        dict(root="pelvis", spine="spine", chest="spine.003", neck="neck", head="head"),
    ),
    "mixamo": (
        lambda side, word: f"mixamorig:{side.title()}{word}",
        dict(
            clavicle="Shoulder",
            shoulder="Arm",
            elbow="ForeArm",
            hand="Hand",
            hip="UpLeg",
            knee="Leg",
            foot="Foot",
            toes="ToeBase",
        ),
        dict(
            root="mixamorig:Hips", spine="mixamorig:Spine", chest="mixamorig:Spine2", neck="mixamorig:Neck", head="mixamorig:Head"
        ),
    ),
    "xsens": (
        lambda side, word: f"{side.title()}{word}",
        dict(
            clavicle="Shoulder",
            shoulder="UpperArm",
            elbow="ForeArm",
            hand="Hand",
            hip="UpperLeg",
            knee="LowerLeg",
            foot="Foot",
            toes="Toe",
        ),
        dict(root="Pelvis", spine="L5", chest="T8", neck="Neck", head="Head"),
    ),
    "biped": (
        lambda side, word: f"Bip01 {side[0].upper()} {word}",
        dict(
            clavicle="Clavicle",
            shoulder="UpperArm",
            elbow="Forearm",
            hand="Hand",
            hip="Thigh",
            knee="Calf",
            foot="Foot",
            toes="Toe0",
        ),
        dict(root="Bip01 Pelvis", spine="Bip01 Spine", chest="Bip01 Spine2", neck="Bip01 Neck", head="Bip01 Head"),
    ),
    "daz": (
        lambda side, word: f"{side[0]}{word}",
        dict(
            clavicle="Collar", shoulder="Shldr", elbow="ForeArm", hand="Hand", hip="Thigh", knee="Shin", foot="Foot", toes="Toe"
        ),
        dict(root="hip", spine="abdomen", chest="chest", neck="neck", head="head"),
    ),
    "unreal": (
        lambda side, word: f"{word}_{side[0]}",
        dict(
            clavicle="clavicle",
            shoulder="upperarm",
            elbow="lowerarm",
            hand="hand",
            hip="thigh",
            knee="calf",
            foot="foot",
            toes="ball",
        ),
        dict(root="pelvis", spine="spine_01", chest="spine_03", neck="neck_01", head="head"),
    ),
    "plain": (
        lambda side, word: f"{side.title()}{word}",
        dict(
            clavicle="Collar", shoulder="Shoulder", elbow="Elbow", hand="Hand", hip="Hip", knee="Knee", foot="Ankle", toes="Toes"
        ),
        dict(root="Hips", spine="Abdomen", chest="Chest", neck="Neck", head="Head"),
    ),
}
SHAPES = [  # (unit, up) per file, cycled through the conventions
    ("m", "+Z"),
    ("mm", "+Y"),
    ("inch", "-Z"),
    ("cm", "+X"),
    ("ft", "+Z"),
    ("m", "-X"),
    ("mm", "+Z"),
    ("inch", "-Y"),
]


def renamed(motion, convention):
    """Own name → the convention's name for every point: roles by the convention's words, the rest by
    their own words with the convention's side marks (sites as the reader names them: parent + "_end")."""
    side_name, parts, centre = CONVENTIONS[convention]
    prefix = "Bip01 " if convention == "biped" else "mixamorig:" if convention == "mixamo" else ""
    by_point = {}
    for role, own in motion.roles.joints.items():
        side, _, part = role.partition("_")
        if part in parts:
            by_point.setdefault(own, side_name(side, parts[part]))
        elif role in centre:
            by_point.setdefault(own, centre[role])
    names = {}
    skeleton = motion.skeleton
    for i, own in enumerate(skeleton.names):
        if i >= skeleton.n_joints:
            names[own] = names[skeleton.names[skeleton.parents[i]]] + "_end"
            continue
        side, _ = side_and_key(own)
        word = re.sub(r"^(Left|Right|L|R)(?=[A-Z])", "", own)
        name = by_point.get(own) or (side_name(side, word) if side else prefix + word + "X")
        while name in names.values():
            name += "1"
        names[own] = name
    return names


def reference(tmp_path, source):
    """A real recording as our writer writes it (cm, +Y up), read back: the reference every variant matches."""
    motion = wb.load_motion(source)
    motion = replace(motion, rotations=motion.rotations[:400], root_positions=motion.root_positions[:400])
    path = tmp_path / "reference.bvh"
    wb.save_bvh(motion, path)
    return wb.load_motion(path, fps=None)


@pytest.fixture(scope="module", params=["cmu", "dance_b"])
def ref(request, tmp_path_factory):
    source = "/usr/share/assimp/models/BVH/01_01.bvh" if request.param == "cmu" else "deepmimic:dance_b"
    return reference(tmp_path_factory.mktemp(request.param), source)


def roles_back(motion, names):
    """The motion's roles in the reference's own names."""
    back = {v: k for k, v in names.items()}
    return {role: back[joint] for role, joint in motion.roles.joints.items()}


@pytest.mark.parametrize("convention, shape", list(zip(CONVENTIONS, SHAPES)))
def test_every_convention_unit_and_up_axis_gives_the_same_body(tmp_path, ref, convention, shape):
    unit, up = shape
    names = renamed(ref, convention)
    rng = np.random.default_rng(len(convention))
    orders = ["".join(rng.permutation(list("XYZ"))) for _ in range(ref.skeleton.n_joints)]
    path = tmp_path / f"{convention}.bvh"
    wb.save_bvh(ref, path, names=names, orders=orders, positions_everywhere=True, unit=unit, up=up)
    assert f"CHANNELS 6 Xposition Yposition Zposition {' '.join(a + 'rotation' for a in orders[1])}" in path.read_text()

    motion = wb.load_motion(path, fps=None)
    assert (motion.unit, motion.up) == (unit, up)
    assert roles_back(motion, names) == ref.roles.joints
    for role in ("right_shoulder", "left_elbow", "right_hand", "left_hip", "right_knee", "left_foot", "neck"):
        if motion.roles.joints[role] in motion.skeleton.joint_names:  # an End Site has no name of its own
            assert motion.roles.how[role] == "body, names agree", (role, motion.roles.how[role])
    assert not any(how.startswith("names say") for how in motion.roles.how.values()), motion.roles.report()
    assert np.abs(motion.positions() - ref.positions()).max() < 1e-3
    assert np.abs(motion.root_positions - ref.root_positions).max() < 1e-3
    assert motion.skeleton.index("right_hand") == ref.skeleton.index("right_hand")


def test_meaningless_names_still_get_their_roles_from_the_body(tmp_path, ref):
    names = {n: f"joint{i + 1}" for i, n in enumerate(ref.skeleton.joint_names)}
    names.update(
        {
            n: names[ref.skeleton.names[ref.skeleton.parents[i]]] + "_end"
            for i, n in enumerate(ref.skeleton.names)
            if i >= ref.skeleton.n_joints
        }
    )
    path = tmp_path / "joints.bvh"
    wb.save_bvh(ref, path, names=names, unit="mm", up="+Z")
    motion = wb.load_motion(path, fps=None)
    assert roles_back(motion, names) == ref.roles.joints
    assert set(motion.roles.how.values()) == {"body"}
    assert (motion.unit, motion.up) == ("mm", "+Z")


def test_left_and_right_names_swapped_the_body_wins_and_says_so(tmp_path, ref):
    def swapped(name):
        return re.sub(
            r"left|right|Left|Right|^L(?=[A-Z])|^R(?=[A-Z])",
            lambda m: {"left": "right", "right": "left", "Left": "Right", "Right": "Left", "L": "R", "R": "L"}[m[0]],
            name,
        )

    names = {n: swapped(n) for n in ref.skeleton.names}
    path = tmp_path / "swapped.bvh"
    wb.save_bvh(ref, path, names=names)
    motion = wb.load_motion(path, fps=None)
    assert roles_back(motion, names) == ref.roles.joints
    elbow = motion.roles.joints["right_elbow"]
    assert motion.roles.how["right_elbow"] == f"names say {swapped(elbow)}, body says {elbow}"
    assert "names say" in motion.roles.report()


def test_the_reference_roles(cmu_dir):
    """The roles themselves, on the real files as they are."""
    cmu = wb.load_motion(cmu_dir / "01_01.bvh")
    assert {
        r: cmu.roles.joints[r]
        for r in (
            "right_clavicle",
            "right_shoulder",
            "right_elbow",
            "right_hand",
            "left_hip",
            "left_knee",
            "left_foot",
            "left_toes",
            "spine",
            "chest",
            "neck",
            "head",
        )
    } == {
        "right_clavicle": "RightShoulder",
        "right_shoulder": "RightArm",
        "right_elbow": "RightForeArm",
        "right_hand": "RightHand",
        "left_hip": "LeftUpLeg",
        "left_knee": "LeftLeg",
        "left_foot": "LeftFoot",
        "left_toes": "LeftToeBase",
        "spine": "LowerBack",
        "chest": "Spine1",
        "neck": "Neck",
        "head": "Head",
    }
    boxing = wb.load_motion(cmu_dir / "Boxing_Toes.bvh")
    assert [boxing.roles.joints[r] for r in ("right_clavicle", "right_shoulder", "right_elbow", "right_hand", "right_toes")] == [
        "RightCollar",
        "RightShoulder",
        "RightElbow",
        "RightWrist",
        "RightToes",
    ]
    dance = wb.load_motion("deepmimic:dance_a")
    assert dance.skeleton.aliases == {
        "root": "root",
        "spine": "chest",
        "neck": "neck",
        "head": "neck_end",
        "right_shoulder": "right_shoulder",
        "right_elbow": "right_elbow",
        "right_hand": "right_wrist",
        "left_shoulder": "left_shoulder",
        "left_elbow": "left_elbow",
        "left_hand": "left_wrist",
        "right_hip": "right_hip",
        "right_knee": "right_knee",
        "right_foot": "right_ankle",
        "left_hip": "left_hip",
        "left_knee": "left_knee",
        "left_foot": "left_ankle",
    }
    assert "clavicle" not in " ".join(dance.roles.joints) and "toes" not in " ".join(dance.roles.joints)


def test_every_bundled_clip_has_the_same_roles(dance_a, pybullet_clips):
    """Crawling, rolling and getting up included: the sides come from the body's own frame, not the world's."""
    for clip in wb.core.motion.deepmimic.bundled_clips():
        assert wb.load_motion(f"deepmimic:{clip}", fps=None).roles.joints == dance_a.roles.joints, clip


def test_mirroring_pairs_a_unity_named_skeleton(tmp_path, ref):
    names = renamed(ref, "unity")
    path = tmp_path / "unity.bvh"
    wb.save_bvh(ref, path, names=names)
    motion = wb.load_motion(path, fps=None)
    perm = motion.skeleton.mirror_pairs()
    back = {v: k for k, v in names.items()}
    assert [back[motion.skeleton.names[j]] for j in perm] == [ref.skeleton.names[j] for j in ref.skeleton.mirror_pairs()]
    paired = {motion.skeleton.names[i]: motion.skeleton.names[j] for i, j in enumerate(perm) if i != j}
    assert paired[names[ref.roles.joints["right_hand"]]] == names[ref.roles.joints["left_hand"]]
    assert np.abs(motion.mirrored().positions(world=True) - ref.mirrored().positions(world=True)).max() < 1e-3


def test_overrides_and_role_files(tmp_path, cmu_dir):
    path = cmu_dir / "01_01.bvh"
    motion = wb.load_motion(path, fps=None, roles={"right_hand": "RightFingerBase"})
    assert motion.roles.joints["right_hand"] == "RightFingerBase" and motion.roles.how["right_hand"] == "role file"
    assert motion.skeleton.index("right_hand") == motion.skeleton.index("RightFingerBase")
    role_file = tmp_path / "roles.json"
    role_file.write_text(json.dumps({"head": "Neck1"}))
    assert wb.load_motion(path, fps=None, roles=role_file).roles.joints["head"] == "Neck1"

    role_file.write_text(json.dumps({"right_hand": "Hand_X"}))
    with pytest.raises(
        wb.SkeletonError, match=rf"{re.escape(str(role_file))}: role 'right_hand' names 'Hand_X', which .* does not have"
    ):
        wb.load_motion(path, roles=role_file)
    role_file.write_text(json.dumps({"tail": "Hips"}))
    with pytest.raises(wb.SkeletonError, match=rf"{re.escape(str(role_file))}: unknown role 'tail'"):
        wb.load_motion(path, roles=role_file)
    role_file.write_text("{not json")
    with pytest.raises(wb.SkeletonError, match=rf"{re.escape(str(role_file))}: the role file is not JSON"):
        wb.load_motion(path, roles=role_file)
    with pytest.raises(wb.SkeletonError, match="roles=: role 'head' names 'Skull'"):
        wb.load_motion(path, roles={"head": "Skull"})


def test_unit_and_up_overrides(tmp_path, ref):
    path = tmp_path / "zup.bvh"
    wb.save_bvh(ref, path, unit="m", up="+Z")
    auto = wb.load_motion(path, fps=None)
    given = wb.load_motion(path, fps=None, unit="m", up="+Z")
    assert np.array_equal(auto.positions(), given.positions())
    as_cm = wb.load_motion(path, fps=None, unit="cm")
    assert np.allclose(as_cm.skeleton.offsets * 100, auto.skeleton.offsets)
    with pytest.raises(wb.MotionFileError, match=r"zup.bvh: up axis 'sideways' not known; choose one of \+Y, \+Z"):
        wb.load_motion(path, up="sideways")
    with pytest.raises(
        wb.SkeletonError,
        match=r"zup.bvh: up axis -Z makes no sense here: with -Z up the dancer stands on "
        r"its head; its poses stand along \+Z \(give --up \+Z or auto",
    ):
        wb.load_motion(path, up="-Z")
    assert wb.load_motion(path, up="+X").up == "+X"  # a dancer lying down (or crawling) is the user's to say


def test_the_body_sets_the_unit_where_the_rest_pose_cannot(tmp_path, ref):
    """A T-pose file whose limbs lie along X in the rest pose (the 22-joint Unity-style file of issue
    15 was guessed as inches): every offset along the bone's own X, the rotations carry the pose."""
    skeleton = ref.skeleton

    def turn_x_to(v):  # the rotation taking +X to the direction of v
        v = v / np.linalg.norm(v)
        axis = np.cross([1.0, 0, 0], v)
        s, c = np.linalg.norm(axis), v[0]
        if s < 1e-9:
            return np.array([1.0, 0, 0, 0]) if c > 0 else np.array([0.0, 0, 0, 1.0])
        half = np.arctan2(s, c) / 2
        return np.concatenate([[np.cos(half)], np.sin(half) * axis / s])

    # each joint's frame turned by pre so that its child's offset reads along X (joints with several
    # children keep theirs); the rotations turned to match, so that every position stays the same
    n_joints = skeleton.n_joints
    children = [[c for c in range(len(skeleton.names)) if skeleton.parents[c] == j] for j in range(n_joints)]
    pre = np.tile([1.0, 0, 0, 0], (n_joints, 1))
    for j in range(n_joints):
        if len(children[j]) == 1 and np.linalg.norm(skeleton.offsets[children[j][0]]) > 1e-9:
            pre[j] = quat_conj(turn_x_to(skeleton.offsets[children[j][0]]))
    offsets = skeleton.offsets.copy()
    for i in range(1, len(skeleton.names)):
        offsets[i] = quat_rotate(pre[skeleton.parents[i]], skeleton.offsets[i])
    parent_pre = np.array([pre[p] if p >= 0 else [1.0, 0, 0, 0] for p in skeleton.parents[:n_joints]])
    rotations = quat_mul(quat_mul(parent_pre, ref.rotations), quat_conj(pre))
    tpose = wb.Motion(replace(skeleton, offsets=offsets), rotations, ref.root_positions, ref.fps)
    assert np.allclose(tpose.positions(), ref.positions(), atol=1e-6)
    path = tmp_path / "along_x.bvh"
    wb.save_bvh(tpose, path)
    motion = wb.load_motion(path, fps=None)
    assert motion.unit == "cm" and roles_back(motion, {n: n for n in skeleton.names}) == ref.roles.joints


def pruned(skeleton, rotations, top):
    """The skeleton and rotations without the subtree of the point ``top``."""
    gone = {skeleton.index(top)}
    for i, p in enumerate(skeleton.parents):
        if p in gone:
            gone.add(i)
    keep = [i for i in range(len(skeleton.names)) if i not in gone]
    new = {old: k for k, old in enumerate(keep)}
    joints = [i for i in keep if i < skeleton.n_joints]
    return (
        wb.Skeleton(
            tuple(skeleton.names[i] for i in keep),
            tuple(new.get(skeleton.parents[i], -1) for i in keep),
            skeleton.offsets[keep],
            len(joints),
        ),
        rotations[:, joints],
    )


def quadruped(tmp_path, tail=True):
    """A dog: four legs hanging from a level spine, a head out in front and a tail; it trots a little."""
    names = [
        "pelvis",
        "tail1",
        "tail2",
        "spine",
        "chest",
        "neck",
        "head",
        "lf_upper",
        "lf_lower",
        "lf_paw",
        "rf_upper",
        "rf_lower",
        "rf_paw",
        "lh_upper",
        "lh_lower",
        "lh_paw",
        "rh_upper",
        "rh_lower",
        "rh_paw",
    ]
    parents = [-1, 0, 1, 0, 3, 4, 5, 4, 7, 8, 4, 10, 11, 0, 13, 14, 0, 16, 17]
    offsets = [
        [0, 0, 0],
        [-10, 2, 0],
        [-15, 0, 0],
        [20, 0, 0],
        [25, 0, 0],
        [12, 10, 0],
        [10, 5, 0],
        [0, -5, -8],
        [0, -20, 0],
        [0, -20, 0],
        [0, -5, 8],
        [0, -20, 0],
        [0, -20, 0],
        [0, -5, -8],
        [0, -22, 0],
        [0, -20, 0],
        [0, -5, 8],
        [0, -22, 0],
        [0, -20, 0],
    ]
    names += [n + "_end" for n in ("tail2", "head", "lf_paw", "rf_paw", "lh_paw", "rh_paw")]
    parents += [2, 6, 9, 12, 15, 18]
    offsets += [[-10, 0, 0], [8, 0, 0], [4, -2, 0], [4, -2, 0], [4, -2, 0], [4, -2, 0]]
    skeleton = wb.Skeleton(tuple(names), tuple(parents), np.array(offsets, float), 19)
    t = np.linspace(0, 2 * np.pi, 60)
    angles = np.zeros((60, 19, 3))
    angles[:, [7, 16], 2] = 25 * np.sin(t)[:, None]
    angles[:, [10, 13], 2] = -25 * np.sin(t)[:, None]
    angles[:, [8, 11, 14, 17], 2] = 20 + 15 * np.cos(t)[:, None]
    rotations = wb.quat.quat_from_euler(angles, "XYZ")
    if not tail:
        skeleton, rotations = pruned(skeleton, rotations, "tail1")
    path = tmp_path / ("dog.bvh" if tail else "tailless_dog.bvh")
    write_bvh(path, skeleton, rotations, np.tile([0, 60.0, 0], (60, 1)), 30)
    return path


def test_what_is_not_humanoid_enough_is_refused_by_name(tmp_path, ref):
    with pytest.raises(wb.SkeletonError, match="dog.bvh: not humanoid enough to find its legs and arms: its limbs .*tail2_end"):
        wb.load_motion(quadruped(tmp_path))
    with pytest.raises(
        wb.SkeletonError,
        match=r"tailless_dog.bvh: not humanoid enough to find its up axis: it does not stand: "
        r"with \+X up, its feet are not below its hips.*--up",
    ):
        wb.load_motion(quadruped(tmp_path, tail=False))

    prop = wb.Skeleton(
        ("handle", "shaft", "tip", "tip_end"), (-1, 0, 1, 2), np.array([[0, 0, 0], [0, 10, 0], [0, 30, 0], [0, 5, 0.0]]), 3
    )
    write_bvh(tmp_path / "prop.bvh", prop, np.tile([1.0, 0, 0, 0], (5, 3, 1)), np.zeros((5, 3)), 30)
    with pytest.raises(
        wb.SkeletonError,
        match=r"prop.bvh: not humanoid enough to find its head, hands and feet: the tree has "
        r"1 limb end.*name neck, head, right_shoulder.* in a role file "
        r"\(--roles roles.json holding \{\"left_hand\": \"JointName\", ...\}",
    ):
        wb.load_motion(tmp_path / "prop.bvh")

    one_arm, rotations = pruned(ref.skeleton, ref.rotations, ref.roles.joints["left_shoulder"])
    write_bvh(tmp_path / "one_arm.bvh", one_arm, rotations, ref.root_positions, 50)
    with pytest.raises(
        wb.SkeletonError, match=r"one_arm.bvh: not humanoid enough to find its (arms|head, hands and feet): .*role file"
    ):
        wb.load_motion(tmp_path / "one_arm.bvh")


def test_a_role_file_can_stand_in_for_the_body(tmp_path):
    """A body the workbench cannot make out (the dog) loads when a role file names every common role."""
    path = quadruped(tmp_path)
    roles = {
        "neck": "neck",
        "head": "head",
        "right_shoulder": "rf_upper",
        "right_elbow": "rf_lower",
        "right_hand": "rf_paw",
        "left_shoulder": "lf_upper",
        "left_elbow": "lf_lower",
        "left_hand": "lf_paw",
        "right_hip": "rh_upper",
        "right_knee": "rh_lower",
        "right_foot": "rh_paw",
        "left_hip": "lh_upper",
        "left_knee": "lh_lower",
        "left_foot": "lh_paw",
    }
    motion = wb.load_motion(path, roles=roles, up="+Y")
    assert motion.skeleton.index("right_hand") == motion.skeleton.index("rf_paw") and motion.up == "+Y"
    assert motion.roles.how["right_hand"] == "role file"


def test_height_and_the_instrument_scale_with_the_dancer(dance_a):
    assert body_height(dance_a.skeleton) == pytest.approx(REFERENCE_HEIGHT_CM, abs=0.05)
    assert wb.Instrument(dance_a.skeleton).bank.config == wb.BankConfig()
    tall = replace(dance_a.skeleton, offsets=dance_a.skeleton.offsets * 1.2)
    config = wb.Instrument(tall).bank.config
    assert (config.radius_cm, config.bottom_cm, config.top_cm) == pytest.approx((60.0, -96.0, 90.0))
    # the tall dancer's hands and feet are as near the filters, relative to the radius, as the reference's
    small = wb.Instrument(replace(dance_a.skeleton, offsets=dance_a.skeleton.offsets * 0.8)).bank.positions()
    assert np.allclose(small, wb.Instrument(dance_a.skeleton).bank.positions() * 0.8)
    assert wb.BankConfig.for_height(REFERENCE_HEIGHT_CM) == wb.BankConfig()


def test_cmu_heights(cmu_dir):
    for name, low, high in (("01_01.bvh", 120, 160), ("Boxing_Toes.bvh", 150, 185)):
        motion = wb.load_motion(cmu_dir / name, fps=None)
        assert low < body_height(motion.skeleton) < high
        standing = np.percentile(np.ptp(motion.positions()[:, :, 1], axis=1), 95)
        assert 0.9 < standing / body_height(motion.skeleton) < 1.3


@pytest.mark.parametrize(
    "name, side, key",
    [
        ("UpperArm_R", "right", "upperarm"),
        ("upper_arm.L", "left", "upperarm"),
        ("mixamorig:LeftForeArm", "left", "forearm"),
        ("Bip01 L Toe0", "left", "toe"),
        ("lShldr", "left", "shldr"),
        ("rHand", "right", "hand"),
        ("hand_r", "right", "hand"),
        ("RUArm", "right", "uarm"),
        ("LHipJoint", "left", "hip"),
        ("lhumerus", "left", "humerus"),
        ("L5", None, "l"),
        ("T8", None, "t"),
        ("joint7", None, ""),
        ("Spine1", None, "spine"),
        ("RightHandIndex1", "right", "handindex"),
    ],
)
def test_side_marks_and_part_words(name, side, key):
    assert side_and_key(name) == (side, key)


def test_a_single_frame_or_a_second_gives_the_same_roles(tmp_path, ref):
    """A T-pose file of one frame, or one second of the dance: the roles need no long recording."""
    for start, frames in ((0, 1), (ref.n_frames // 2, 1), (ref.n_frames // 4, 50)):
        part = replace(
            ref, rotations=ref.rotations[start : start + frames], root_positions=ref.root_positions[start : start + frames]
        )
        wb.save_bvh(part, tmp_path / "part.bvh", unit="inch", up="-Z")
        motion = wb.load_motion(tmp_path / "part.bvh", fps=None)
        assert motion.roles.joints == ref.roles.joints and (motion.unit, motion.up) == ("inch", "-Z"), (start, frames)


def test_puppeteer_info_prints_roles_unit_up_and_height(tmp_path, ref, capsys):
    from workbench.cli import build_parser, main

    path = tmp_path / "zup.bvh"
    wb.save_bvh(ref, path, names=renamed(ref, "blender"), unit="m", up="+Z")
    role_file = tmp_path / "roles.json"
    toe_tip = next(
        n for n in ref.skeleton.site_names if n.startswith(ref.roles.joints.get("right_toes", ref.roles.joints["right_foot"]))
    )
    role_file.write_text(json.dumps({"right_toes": renamed(ref, "blender")[toe_tip]}))
    assert main(["info", str(path), "--roles", str(role_file)]) == 0
    out = capsys.readouterr().out
    assert "unit:     m in the source" in out and "up:       +Z in the source" in out
    height = float(re.search(r"height: +([\d.]+) cm", out)[1])
    assert height == pytest.approx(body_height(ref.skeleton), abs=0.1)
    assert re.search(r"right_hand +(hand\.R|forearm\.R_end) +body", out) and re.search(r"right_toes +\S+_end +role file", out)
    assert main(["info", str(path), "--unit", "cm", "--up", "+Z"]) == 0
    assert "unit:     cm in the source" in capsys.readouterr().out
    assert main(["info", str(path), "--up", "+W"]) == 2
    assert "up axis '+W' not known" in capsys.readouterr().err
    assert build_parser().parse_args(["train", str(path), "--out", "m", "--roles", str(role_file)]).roles == str(role_file)
