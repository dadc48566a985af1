"""A limb's end put on a point: two-bone inverse kinematics on a pose (the grip of the reach, §5).

The paper's reach shifts the encoding and leaves where the hand ends to the model, which ends it tens of
centimetres from the target (docs/results.md, *The reach*). The grip finishes what the model began: on
each frame of the stream, the elbow (knee) bends so that the limb is as long as the way from the shoulder
(hip) to the target, in the plane the limb already bends in, and the shoulder (hip) swings it there by
the least rotation. Beyond the limb's length the limb points straight at the target. Only the limb's two
joints change, so the rest of the body is the model's; ``weight`` takes a share of each turn.

The limb's joints are reached by walking the path from the root, in NumPy on each quaternion component
(`quat.hamilton`, `quat.rotated`): a step has a few milliseconds, and the forward kinematics of the whole
body costs a millisecond for four frames on a slow laptop, which the walk does in a tenth of it.
"""

from __future__ import annotations

import numpy as np

from ..quat import hamilton, rotated

__all__ = ["limb_chain", "put_limb_end"]

#: the ends that a grip moves, and the joints that move them (common names, after the side)
ENDS = {"hand": ("shoulder", "elbow"), "foot": ("hip", "knee")}
#: how straight the limb may get: at full length a limb has no bend left to follow a target with
STRAIGHTEST = 0.999


def limb_chain(skeleton, point: int) -> tuple[int, int] | None:
    """The upper and middle joints (shoulder and elbow, hip and knee) that move the limb ending at ``point``,
    by the skeleton's roles; None for a point that is no hand or foot (a head reaches by the model alone)."""
    name = skeleton.names[point]
    role = next((r for r, own in skeleton.aliases.items() if own == name), None)
    if role is None or "_" not in role:
        return None
    side, end = role.split("_", 1)
    names = ENDS.get(end)
    if names is None or any(f"{side}_{n}" not in skeleton.aliases for n in names):
        return None
    upper, middle = (skeleton.index(f"{side}_{n}") for n in names)
    return upper, middle


def put_limb_end(rotations: np.ndarray, skeleton, point: int, chain: tuple[int, int], target, weight=1.0) -> np.ndarray:
    """``rotations (T, J, 4)`` with the limb ``chain`` (`limb_chain`) turned so that ``point`` lies at ``target``
    (cm, relative to the root, world axes; ``(3,)`` or ``(T, 3)``), or as near as the limb's length lets it, by
    ``weight`` (a share in [0, 1], or one a frame) of each joint's turn.

    Examples
    --------
    >>> import workbench as wb
    >>> dance = wb.load_motion("deepmimic:dance_a")
    >>> hand = dance.skeleton.index("right_hand")
    >>> turned = put_limb_end(dance.rotations[:4], dance.skeleton, hand, limb_chain(dance.skeleton, hand), (20, 40, 30))
    >>> wb.forward_kinematics(turned, dance.skeleton.offsets, dance.skeleton.parents)[:, hand].round(1)
    array([[20., 40., 30.],
           [20., 40., 30.],
           [20., 40., 30.],
           [20., 40., 30.]])
    """
    upper, middle = chain
    out = np.array(rotations, dtype=np.float64)
    weight = np.broadcast_to(np.asarray(weight, dtype=np.float64), (len(out),))
    glob, place = _walk(out, skeleton, point)
    s, e, h = (np.stack(place[i], axis=-1) for i in (upper, middle, point))
    goal = np.broadcast_to(np.asarray(target, dtype=np.float64), s.shape)
    to_upper, to_end = s - e, h - e
    a, b = _norm(to_upper), _norm(to_end)
    want = np.clip(_norm(goal - s), np.abs(a - b) + 1e-6, STRAIGHTEST * (a + b))
    # the bend: the angle at the middle joint that makes the limb as long as the way to the target, in the
    # plane it bends in now (a straight limb: any plane through the target)
    axis = _cross(to_upper, to_end)
    axis = np.where((_norm(axis) > 1e-6 * a * b)[:, None], axis, _cross(goal - s, _other(goal - s)))
    now = np.arccos(np.clip((to_upper * to_end).sum(-1) / (a * b), -1.0, 1.0))
    wanted = np.arccos(np.clip((a * a + b * b - want * want) / (2 * a * b), -1.0, 1.0))
    bend = _about(axis, weight * (wanted - now))
    _turn(out, glob, skeleton.parents, middle, bend)
    h = e + np.stack(rotated(bend, tuple(to_end.T)), axis=-1)
    # the swing: the upper joint turns the limb's end toward the target, the least way
    u, v = h - s, goal - s
    cross = _cross(u, v)
    axis = np.where((_norm(cross) > 1e-9 * _norm(u) * _norm(v))[:, None], cross, _cross(u, _other(u)))
    _turn(out, glob, skeleton.parents, upper, _about(axis, weight * np.arctan2(_norm(cross), (u * v).sum(-1))))
    return out


def _walk(rotations, skeleton, point) -> tuple[dict, dict]:
    """The global rotation (components, ``(T,)`` each) of each joint from the root to ``point``, and the
    position of each point on the way."""
    path = [point]
    while skeleton.parents[path[-1]] >= 0:
        path.append(skeleton.parents[path[-1]])
    zero = np.zeros(len(rotations))
    glob, place = {0: tuple(rotations[:, 0].T)}, {0: (zero, zero, zero)}
    for j in reversed(path[:-1]):
        parent = skeleton.parents[j]
        place[j] = tuple(p + d for p, d in zip(place[parent], rotated(glob[parent], tuple(skeleton.offsets[j]))))
        if j < skeleton.n_joints:
            glob[j] = hamilton(glob[parent], tuple(rotations[:, j].T))
    return glob, place


def _turn(rotations, glob, parents, joint, turn) -> None:
    """``joint``'s local rotation changed in place so that its global one is turned by ``turn`` (world)."""
    parent = glob[parents[joint]]
    inverse = (parent[0], -parent[1], -parent[2], -parent[3])
    local = np.stack(hamilton(inverse, hamilton(turn, hamilton(parent, tuple(rotations[:, joint].T)))), axis=-1)
    rotations[:, joint] = local / _norm(local)[:, None]


def _about(axis, angle) -> tuple:
    """The rotations (components) by ``angle (T,)`` about ``axis (T, 3)`` (any length but zero)."""
    axis = axis / _norm(axis)[:, None]
    sin = np.sin(angle / 2)
    return np.cos(angle / 2), sin * axis[:, 0], sin * axis[:, 1], sin * axis[:, 2]


def _norm(v):
    return np.sqrt((v * v).sum(-1))


def _cross(a, b):
    """``a × b`` for ``(T, 3)`` arrays (`np.cross` costs several times as much on arrays this small)."""
    return np.stack(
        (a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2], a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]),
        axis=-1,
    )


def _other(v):
    """A direction that is not ``v``'s: for a cross product at right angles to ``v``."""
    return np.where((np.abs(v[:, :1]) < 0.9 * _norm(v)[:, None]), [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
