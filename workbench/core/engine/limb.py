"""A limb's end put on a point: two-bone inverse kinematics on a pose (the grip of the reach, §5).

The paper's reach shifts the encoding and leaves where the hand ends to the model, which ends it tens of
centimetres from the target (docs/results.md, *The reach*). The grip finishes what the model began: on
each frame of the stream, the elbow (knee) bends so that the limb is as long as the way from the shoulder
(hip) to the target, in the plane the limb already bends in, and the shoulder (hip) swings it there by
the least rotation. Where the model left the shoulder too far from the target for the arm (a hand's
target among the recorded places of the hand, where the recording leaned and the model's body does not),
the spine leans first: its lowest joint turns the shoulder toward the target by the least rotation that
brings it within reach, at most `MAX_LEAN`. Beyond that the limb points straight at the target. Only the
limb's two joints and the spine's lowest one change, so the rest of the body is the model's; ``weight``
takes a share of each turn.

The limb's joints are reached by walking the path from the root, frame by frame in plain floats (`quat.hamilton`
and `quat.rotated` on components): a step has a few milliseconds for four frames, and on arrays that small
NumPy's cost is its calls, not its arithmetic (the same maths on arrays of components took 1.2 ms a step on
this project's slow laptop, 1.8 ms with the spine's lean; docs/results.md, *The reach*).
"""

from __future__ import annotations

import math

import numpy as np

from ..quat import hamilton, rotated

__all__ = ["limb_chain", "put_limb_end"]

#: the ends that a grip moves, and the joints that move them (common names, after the side)
ENDS = {"hand": ("shoulder", "elbow"), "foot": ("hip", "knee")}
#: how straight the limb may get: at full length a limb has no bend left to follow a target with
STRAIGHTEST = 0.999
#: the share of the limb's length beyond which the spine leans the upper joint toward the target
LEAN_FROM = 0.95
#: the most the spine leans (radians): enough for the recorded places of the hand, not a body folded in two
MAX_LEAN = math.radians(45.0)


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
    frames = len(out)
    weights = np.broadcast_to(np.asarray(weight, dtype=np.float64), (frames,)).tolist()
    goals = np.broadcast_to(np.asarray(target, dtype=np.float64), (frames, 3)).tolist()
    path = _path(skeleton.parents, point)
    spine = _spine_base(skeleton, upper)
    moved = [upper, middle] if spine is None else [spine, upper, middle]
    local = {j: out[:, j].tolist() for j in (0, *path) if j < skeleton.n_joints}
    offsets = {j: tuple(skeleton.offsets[j]) for j in path}
    parents = skeleton.parents
    for t in range(frames):
        quats = {j: q[t] for j, q in local.items()}
        glob, place = _walk(quats, offsets, parents, path)
        goal, w = goals[t], weights[t]
        s, e, h = place[upper], place[middle], place[point]
        a, b = _dist(s, e), _dist(h, e)
        if spine is not None and _dist(goal, s) > LEAN_FROM * (a + b):
            turn = _lean(place[spine], s, goal, LEAN_FROM * (a + b), w)
            quats[spine] = _turned(quats[spine], glob[parents[spine]], turn)
            glob, place = _walk(quats, offsets, parents, path)
            s, e, h = place[upper], place[middle], place[point]
        to_upper, to_end = _sub(s, e), _sub(h, e)
        want = min(max(_dist(goal, s), abs(a - b) + 1e-6), STRAIGHTEST * (a + b))
        # the bend: the angle at the middle joint that makes the limb as long as the way to the target, in the
        # plane it bends in now (a straight limb: any plane through the target)
        axis = _cross(to_upper, to_end)
        if _length(axis) <= 1e-6 * a * b:
            axis = _cross(_sub(goal, s), _other(_sub(goal, s)))
        now = math.acos(_clip(_dot(to_upper, to_end) / (a * b)))
        wanted = math.acos(_clip((a * a + b * b - want * want) / (2 * a * b)))
        bend = _about(axis, w * (wanted - now))
        quats[middle] = _turned(quats[middle], glob[parents[middle]], bend)
        h = _add(e, rotated(bend, to_end))
        # the swing: the upper joint turns the limb's end toward the target, the least way
        u, v = _sub(h, s), _sub(goal, s)
        cross = _cross(u, v)
        size = _length(cross)
        if size <= 1e-9 * _length(u) * _length(v):
            cross = _cross(u, _other(u))
        swing = _about(cross, w * math.atan2(size, _dot(u, v)))
        quats[upper] = _turned(quats[upper], glob[parents[upper]], swing)
        for j in moved:
            local[j][t] = quats[j]
    for j in moved:
        out[:, j] = local[j]
    return out


def _path(parents, point) -> list[int]:
    """The joints from the root's child down to ``point``."""
    path = [point]
    while parents[path[-1]] > 0:
        path.append(parents[path[-1]])
    return path[::-1]


def _spine_base(skeleton, upper: int) -> int | None:
    """The joint on the way from the root to ``upper`` whose parent is the root (the spine's lowest), or None
    where ``upper`` hangs from the root itself (a hip: leaning the root would move the whole body)."""
    joint = skeleton.parents[upper]
    if joint <= 0:
        return None
    while skeleton.parents[joint] > 0:
        joint = skeleton.parents[joint]
    return joint


def _walk(quats, offsets, parents, path) -> tuple[dict, dict]:
    """One frame's global rotation of each joint on ``path`` (and the root's) and the position of each."""
    glob, place = {0: quats[0]}, {0: (0.0, 0.0, 0.0)}
    for j in path:
        parent = parents[j]
        place[j] = _add(place[parent], rotated(glob[parent], offsets[j]))
        if j in quats:
            glob[j] = hamilton(glob[parent], quats[j])
    return glob, place


def _lean(base, upper, goal, reach, weight) -> tuple:
    """The world turn about ``base`` that brings ``upper`` within ``reach`` of ``goal`` the least way, by
    ``weight`` of it and at most `MAX_LEAN`."""
    u, v = _sub(upper, base), _sub(goal, base)
    r, d = _length(u), _length(v)
    cross = _cross(u, v)
    size = _length(cross)
    now = math.atan2(size, _dot(u, v))  # the angle at the base between the upper joint and the goal
    allowed = math.acos(_clip((r * r + d * d - reach * reach) / (2 * r * d)))  # the widest within reach
    if size <= 1e-9 * r * d:
        cross = _cross(u, _other(u))
    return _about(cross, weight * min(max(now - allowed, 0.0), MAX_LEAN))


def _turned(local, parent, turn) -> tuple:
    """A joint's local rotation with its global one turned by ``turn`` (world), its parent's global ``parent``."""
    inverse = (parent[0], -parent[1], -parent[2], -parent[3])
    w, x, y, z = hamilton(inverse, hamilton(turn, hamilton(parent, local)))
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


def _about(axis, angle) -> tuple:
    """The rotation by ``angle`` about ``axis`` (any length but zero)."""
    sin = math.sin(angle / 2) / _length(axis)
    return math.cos(angle / 2), sin * axis[0], sin * axis[1], sin * axis[2]


def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def _sub(a, b):
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _length(v):
    return math.sqrt(_dot(v, v))


def _dist(a, b):
    return _length(_sub(a, b))


def _clip(cos):
    return min(max(cos, -1.0), 1.0)


def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _other(v):
    """A direction that is not ``v``'s: for a cross product at right angles to ``v``."""
    return (1.0, 0.0, 0.0) if abs(v[0]) < 0.9 * _length(v) else (0.0, 1.0, 0.0)
