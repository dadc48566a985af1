"""One engine step's maths (docs/design.md §3–5): the window at the playhead, under the controls, to the
decoded sequence that the blender takes.

Functions of the codec, the controls and the window (and, for `align`, the streams it is blended into):
the engine reads its controls, recording and indices once under its lock and hands them here, and keeps
what lasts from step to step (the playhead, the blenders, the random walk, the controls' glide) itself,
so that this part can be read, tested and timed on its own.

Examples
--------
>>> import workbench as wb
>>> model, motion = wb.load_model(), wb.load_motion("deepmimic:dance_a")
>>> engine = wb.Engine(model, motion)
>>> engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=5, int=5)
>>> z = encode(model.codec, engine.controls, motion.rotations[:8])
>>> decode(model.codec, engine.controls, z, motion.skeleton).shape
(8, 13, 4)
"""

from __future__ import annotations

import numpy as np

from ..fk import forward_kinematics, forward_kinematics_with_rotations
from ..quat import quat_conj, quat_from_axis_angle, quat_mul, quat_power, quat_rotate
from .controls import Controls
from .index import window_positions

__all__ = ["encode", "plain_encoding", "glide", "align", "reach_shift", "grip_pose", "decode", "rest_facing", "look"]


def encode(codec, controls: Controls, window: np.ndarray) -> np.ndarray:
    """The encoding of the last of ``controls.enc`` passes of ``window (L, J, 4)``: iterative autoencoding,
    with the held joint overwritten in the input of each of the first int passes (a pass's input is the
    previous pass's output; int = 0: never, which is iterative autoencoding alone)."""
    x = window.astype(np.float32)
    o = controls.orientation
    for i in range(controls.enc):
        if o is not None and i < controls.int:
            x[:, o.joint] = o.quat
        z = codec.encode(x)
        if i < controls.enc - 1:
            x = codec.decode(z)
    return z.astype(np.float64)


def plain_encoding(codec, controls: Controls, window: np.ndarray, z: np.ndarray) -> np.ndarray:
    """One plain pass's encoding of ``window``: ``z`` (`encode`'s) itself where that was one pass with
    nothing written in."""
    if controls.enc > 1 or (controls.orientation is not None and controls.int > 0):
        return codec.encode(window.astype(np.float32)).astype(np.float64)
    return z


def glide(plain: np.ndarray, z: np.ndarray, shift, added: np.ndarray, pole: float) -> tuple:
    """``(z, added)``: the step's encoding with what the controls add to the window's plain encoding
    ``plain`` low-passed from step to step, and that new low-passed ``added`` (``added``: the last step's;
    pole ``pole``). ``z`` is `encode`'s, ``shift`` what position control and navigation add to it.

    Each window's passes settle on a fixed point of their own, and consecutive windows' points lie apart
    as if at random; the reach's nearest encodings change by jumps: blended, both tremble the body at
    4–11 Hz (docs/design.md §4, docs/results.md). The dance that the plain encoding carries passes
    unfiltered; a held pose or a reach shows in full after a few steps."""
    added = pole * added + (1 - pole) * (z + shift - plain)
    return plain + added, added


def align(sequence: np.ndarray, plain_sequence: np.ndarray, stream, plain_stream, share: float, controls: Controls) -> np.ndarray:
    """``sequence`` (decoded under the controls) turned, joint by joint, toward the ``stream`` it is blended
    into by ``share`` of what the controls add to its disagreement with it: its own disagreement
    (`StreamBlender.disagreement`) less the plain pass's ``plain_sequence``'s with the ``plain_stream``.

    Under a control, consecutive decoded windows disagree where they overlap about twice as much as plain
    ones, while each window moves no more than the recording, and the blend turns the disagreement into the
    body's tremor (docs/results.md). What the plain windows disagree about passes as the paper blends it;
    what the controls add to it is carried over from window to window, ``share`` of it kept a step, and the
    dance under the control is damped with it (measured there). The held joint, set in every frame at
    int = enc, stays as set."""
    excess = quat_mul(stream.disagreement(sequence), quat_conj(plain_stream.disagreement(plain_sequence)))
    if controls.held_throughout:
        excess[controls.orientation.joint] = (1.0, 0.0, 0.0, 0.0)
    return quat_mul(quat_power(excess, share)[None], sequence)


def reach_shift(controls: Controls, indices: dict, window: np.ndarray, skeleton) -> np.ndarray | float:
    """The latent difference that the paper's joint position control adds (§5): for each joint reaching by
    it (`Reach.by_difference`), ``sca`` times the mean encoding of the ``png`` windows whose joint lies
    nearest the target less that of the ``png`` nearest where the joint is now; 0 when none does (a grip's
    body is `grip_pose`'s)."""
    papers = [r for r in controls.reaches if r.by_difference]
    if not papers:
        return 0.0
    here = forward_kinematics(window, skeleton.offsets, skeleton.parents)
    shift = 0.0
    for r in papers:
        index = indices[r.point]
        current = window_positions(here[:, r.point], len(window))[0]
        shift = shift + r.sca * (index.mean_encoding(r.target, r.png) - index.mean_encoding(current, r.png))
    return shift


def grip_pose(controls: Controls, indices: dict) -> tuple[np.ndarray, float] | None:
    """What the gripping reaches ask of the body: the mean encoding of the ``png`` recorded windows near each
    target that the model draws best with the joint there (`LatentIndex.grip_encoding`; averaged over the
    reaches), and the share of it to take (their mean sca, at most 1); None when no joint grips.

    The body takes a pose the dancer was recorded in with that hand (foot) there, and the limb finishes
    the way (`limb.put_limb_end`): on a model of several minutes of mocap the paper's difference, glided
    over the dance and aligned with the stream, left the reaching body 5-7 times as far from every
    recorded pose as the plain stream (docs/results.md, *The reach*)."""
    grips = [r for r in controls.reaches if not r.by_difference]
    if not grips:
        return None
    pose = np.mean([indices[r.point].grip_encoding(r.target, r.png) for r in grips], axis=0)
    return pose, float(np.mean([min(r.sca, 1.0) for r in grips]))


def decode(codec, controls: Controls, z: np.ndarray, skeleton) -> np.ndarray:
    """The sequence ``(L, J, 4)`` of encoding ``z``, with the held joint set in it when int = enc, so that
    the set orientation shows fully (the last pass is one of those that overwrite it), and the controls
    that act on the decoded pose applied (`look`)."""
    sequence = codec.decode(z).astype(np.float64)
    if controls.held_throughout:
        sequence[:, controls.orientation.joint] = controls.orientation.quat
    if controls.look_at is not None:
        sequence = look(sequence, skeleton, controls.look_at)
    return sequence


def rest_facing(skeleton) -> np.ndarray:
    """The way the body faces in the rest pose, a unit vector: level, across the line from its right hip
    to its left (world axes are every joint's own at rest, where every rotation is the identity)."""
    rest = skeleton.rest_positions()
    left, right = (rest[skeleton.index(f"{side}_hip")] for side in ("left", "right"))
    forward = np.cross(left - right, (0.0, 1.0, 0.0))
    return forward / np.linalg.norm(forward)


def look(sequence: np.ndarray, skeleton, look_at) -> np.ndarray:
    """``sequence`` with the look-at's joint turned in each frame, the least way, so that its facing
    (`LookAt.forward` in its own frame) points from it at the target."""
    positions, world = forward_kinematics_with_rotations(sequence, skeleton.offsets, skeleton.parents)
    joint, parent = look_at.joint, skeleton.parents[look_at.joint]
    facing = quat_rotate(world[:, joint], look_at.forward)
    wanted = look_at.target - positions[:, joint]
    axis = np.cross(facing, wanted)
    size = np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.arctan2(size[:, 0], (facing * wanted).sum(-1))
    axis = np.where(size > 1e-9, axis / np.maximum(size, 1e-12), (0.0, 1.0, 0.0))  # straight behind: about the vertical
    turn = quat_from_axis_angle(axis, angle)
    out = sequence.copy()
    out[:, joint] = quat_mul(quat_conj(world[:, parent]), quat_mul(turn, world[:, joint]))
    return out
