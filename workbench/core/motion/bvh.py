"""BVH motion files: a reader for what real exporters write, and a writer that standard readers accept.

The reader takes any hierarchy, End Sites, each joint's own channel order, position channels on any
joint, any frame time, tabs or spaces and CRLF. Our skeletons are rigid: position channels on a joint
other than the root set that joint's offset (their mean over the clip). It returns the file's own
lengths and axes; `workbench.core.motion.load_motion` turns them to centimetres and +Y up (`unit_for_height`,
`turned`), once the body's roles say how tall it is and which way is up. The writer can write the same
motion the way other exporters do: other names, channel orders, units and up axes.
"""

from __future__ import annotations

import io
import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import MotionFileError, SkeletonError
from ..quat import quat_conj, quat_from_euler, quat_mul, quat_rotate, quat_to_euler
from .skeleton import Skeleton

#: centimetres per file unit; "cmu" is the unit of the CMU BVH conversions (inches / 0.45)
UNITS = {"m": 100.0, "cm": 1.0, "mm": 0.1, "inch": 2.54, "ft": 30.48, "cmu": 2.54 / 0.45}
#: up axes a file may have, and the rotation (w, x, y, z) that turns each to +Y
UP_AXES = {
    "+Y": (1.0, 0, 0, 0),
    "+Z": (0.5**0.5, -(0.5**0.5), 0, 0),
    "-Z": (0.5**0.5, 0.5**0.5, 0, 0),
    "+X": (0.5**0.5, 0, 0, 0.5**0.5),
    "-X": (0.5**0.5, 0, 0, -(0.5**0.5)),
    "-Y": (0.0, 0, 0, 1.0),
}
_TYPICAL_HEIGHT_CM = 150.0  # an adult's `roles.body_height`: ankles to the head's end, along the bones
_CHANNEL = re.compile(r"^([xyz])(position|rotation)$", re.IGNORECASE)
_DEFAULT_ORDER = "ZYX"


class _Tokens:
    """Header tokens with their line numbers, for messages that point at the fault."""

    def __init__(self, path, lines):
        self.path = path
        self.items = [(tok, n) for n, line in enumerate(lines, start=1) for tok in line.split()]
        self.pos = 0

    def line(self):
        return self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 1

    def next(self, what):
        if self.pos >= len(self.items):
            raise MotionFileError(self.path, f"hierarchy ends early, expected {what}", self.line())
        tok, _ = self.items[self.pos]
        self.pos += 1
        return tok

    def expect(self, word):
        tok = self.next(repr(word))
        if tok.upper() != word.upper():
            raise MotionFileError(self.path, f"expected {word!r}, found {tok!r}", self.items[self.pos - 1][1])

    def number(self, what):
        tok = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise MotionFileError(self.path, f"{what} must be a number, found {tok!r}", self.items[self.pos - 1][1]) from None
        if not np.isfinite(value):
            raise MotionFileError(self.path, f"{what} must be finite, found {tok!r}", self.items[self.pos - 1][1])
        return value

    def rest_of_line(self, what):
        """The tokens up to the end of the current line or a '{' (joint names may contain spaces)."""
        line = self.line()
        words = []
        while self.pos < len(self.items) and self.items[self.pos][1] == line and self.items[self.pos][0] != "{":
            words.append(self.items[self.pos][0])
            self.pos += 1
        if not words:
            raise MotionFileError(self.path, f"missing {what}", line)
        return " ".join(words)


def _parse_hierarchy(path, lines):
    """Joints (name, parent, offset, channels) in file order, and End Sites (parent, offset)."""
    tok = _Tokens(path, lines)
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints, sites, stack = [], [], []
    kind = "ROOT"
    while True:
        if kind in ("ROOT", "JOINT"):
            name = tok.rest_of_line(f"{kind.lower()} name")
            tok.expect("{")
            tok.expect("OFFSET")
            offset = [tok.number(f"OFFSET of {name!r}") for _ in range(3)]
            tok.expect("CHANNELS")
            line = tok.line()
            count = tok.number(f"channel count of {name!r}")
            if count != int(count) or not 0 <= count <= 6:
                raise MotionFileError(path, f"channel count of {name!r} must be 0 to 6, found {count:g}", line)
            channels = []
            for _ in range(int(count)):
                word = tok.next(f"a channel name of {name!r}")
                match = _CHANNEL.match(word)
                if not match:
                    raise MotionFileError(
                        path, f"unknown channel {word!r} on {name!r}; expected Xposition..Zrotation", tok.line()
                    )
                channels.append((match.group(2).lower(), "xyz".index(match.group(1).lower())))
            joints.append((name, stack[-1] if stack else -1, offset, channels))
            stack.append(len(joints) - 1)
        else:  # End Site
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            sites.append((stack[-1], [tok.number("End Site OFFSET") for _ in range(3)]))
            tok.expect("}")
        while True:
            word = tok.next("'JOINT', 'End Site' or '}'")
            upper = word.upper()
            if upper == "}":
                stack.pop()
                if not stack:
                    if tok.pos < len(tok.items):
                        raise MotionFileError(
                            path, f"unexpected {tok.items[tok.pos][0]!r} after the root's '}}' (one ROOT only)", tok.line()
                        )
                    return joints, sites
                continue
            if upper in ("JOINT", "END"):
                kind = upper
                break
            raise MotionFileError(path, f"expected 'JOINT', 'End Site' or '}}', found {word!r}", tok.items[tok.pos - 1][1])


def _frames_header(path, lines, start):
    values = []
    for key, n in (("Frames:", start + 1), ("Frame Time:", start + 2)):
        if n > len(lines):
            raise MotionFileError(path, f"MOTION block ends before {key!r}", n)
        match = re.match(rf"^\s*{key}\s*(\S+)\s*$", lines[n - 1], re.IGNORECASE)
        if not match:
            raise MotionFileError(path, f"expected {key!r} followed by a number, found {lines[n - 1].strip()!r}", n)
        try:
            values.append(float(match.group(1)))
        except ValueError:
            raise MotionFileError(path, f"{key!r} must be followed by a number, found {match.group(1)!r}", n) from None
    frames, frame_time = values
    if frames != int(frames) or frames < 1:
        raise MotionFileError(path, f"'Frames:' must be a whole number of at least 1, found {frames:g}", start + 1)
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise MotionFileError(path, f"'Frame Time:' must be a positive number of seconds, found {frame_time:g}", start + 2)
    return int(frames), frame_time


def _frame_values(path, lines, first, n_frames, n_channels):
    """The ``(n_frames, n_channels)`` values of the frame lines starting at line number ``first``."""
    numbered = [(n, line) for n, line in enumerate(lines[first - 1 :], start=first) if line.strip()]
    if len(numbered) < n_frames:
        raise MotionFileError(
            path, f"truncated MOTION block: 'Frames:' says {n_frames}, the file has {len(numbered)} frame lines", len(lines)
        )
    numbered = numbered[:n_frames]
    try:
        values = np.loadtxt([line for _, line in numbered], dtype=np.float64, ndmin=2, comments=None)
        ok = values.shape == (n_frames, n_channels)
    except ValueError:
        ok = False
    if not ok:  # find the first line at fault, slowly, only when something is wrong
        for n, line in numbered:
            words = line.split()
            if len(words) != n_channels:
                raise MotionFileError(path, f"frame line has {len(words)} values, the hierarchy has {n_channels} channels", n)
            for word in words:
                try:
                    float(word)
                except ValueError:
                    raise MotionFileError(path, f"frame value {word!r} is not a number", n) from None
        # every line is fine by Python's rules (e.g. unusual whitespace that loadtxt does not split on)
        values = np.array([line.split() for _, line in numbered], dtype=np.float64)
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any():
        raise MotionFileError(path, "frame values must be finite (found NaN or infinity)", numbered[int(bad.argmax())][0])
    return values


def unit_for_height(height: float) -> str:
    """The unit in which a body ``height`` long (in the file's unit) is nearest a typical adult (in log scale)."""
    if not height > 0:
        return "cm"
    return min(UNITS, key=lambda u: abs(np.log(height * UNITS[u] / _TYPICAL_HEIGHT_CM)))


def turned(skeleton: Skeleton, rotations, root_positions, turn):
    """The same motion seen turned by the rotation ``turn`` (w, x, y, z): offsets and root positions
    turned, every local rotation conjugated, so that every position comes out turned and the rest pose
    is turned too. Returns ``(skeleton, rotations, root_positions)``."""
    turn = np.asarray(turn, dtype=np.float64)
    conjugate = quat_mul(quat_mul(turn, np.eye(4)), quat_conj(turn))  # row i: turn · e_i · turn⁻¹, linear in e_i
    rotate = quat_rotate(turn, np.eye(3))  # row i: turn applied to the i-th axis
    return (
        replace(skeleton, offsets=skeleton.offsets @ rotate),
        np.asarray(rotations, dtype=np.float64) @ conjugate,
        np.asarray(root_positions, dtype=np.float64) @ rotate,
    )


def read_bvh(path):
    """Read a BVH file at its own frame rate, in its own unit and axes.

    Returns
    -------
    dict with ``skeleton``, ``rotations (T, J, 4)``, ``root_positions (T, 3)`` and ``fps``.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig", errors="replace")
    except OSError as exc:
        raise MotionFileError(path, f"cannot read: {exc.strerror or exc}") from None
    lines = text.splitlines()
    if not text.strip():
        raise MotionFileError(path, "file is empty")
    motion_line = next((n for n, line in enumerate(lines, start=1) if line.strip().upper() == "MOTION"), None)
    if motion_line is None:
        raise MotionFileError(path, "no MOTION block: not a BVH file, or truncated", len(lines))
    joints, sites = _parse_hierarchy(path, lines[: motion_line - 1])
    n_frames, frame_time = _frames_header(path, lines, motion_line)
    n_channels = sum(len(j[3]) for j in joints)
    values = _frame_values(path, lines, motion_line + 3, n_frames, n_channels)

    n_joints = len(joints)
    rotations = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (n_frames, n_joints, 1))
    offsets = np.array([j[2] for j in joints], dtype=np.float64)
    root_positions = np.tile(offsets[0], (n_frames, 1))
    orders = []
    column = 0
    by_order: dict[str, list[tuple[int, list[int]]]] = {}
    for i, (_, _, _, channels) in enumerate(joints):
        rot_columns, order = [], ""
        for kind, axis in channels:
            if kind == "rotation":
                rot_columns.append(column)
                order += "XYZ"[axis]
            elif i == 0:
                root_positions[:, axis] = values[:, column]
            else:
                offsets[i, axis] = values[:, column].mean()
            column += 1
        if order:
            by_order.setdefault(order, []).append((i, rot_columns))
        orders.append(order if len(order) == 3 else _DEFAULT_ORDER)
    for order, members in by_order.items():  # one vectorised conversion per channel order
        index = [i for i, _ in members]
        angles = values[:, [c for _, cols in members for c in cols]].reshape(n_frames, len(index), len(order))
        rotations[:, index] = quat_from_euler(angles, order)

    try:
        skeleton = Skeleton(
            names=tuple(j[0] for j in joints) + tuple(f"{joints[p][0]}_end" for p, _ in sites),
            parents=tuple(j[1] for j in joints) + tuple(p for p, _ in sites),
            offsets=np.concatenate([offsets, np.array([s[1] for s in sites]).reshape(-1, 3)]),
            n_joints=n_joints,
            rotation_orders=tuple(orders),
        )
    except ValueError as exc:  # a SkeletonError (e.g. two joints of one name), or offsets NumPy cannot read
        raise MotionFileError(path, f"not a usable skeleton: {exc}") from None
    return dict(skeleton=skeleton, rotations=rotations, root_positions=root_positions, fps=1.0 / frame_time)


def bvh_hierarchy(skeleton: Skeleton, positions_everywhere: bool = False) -> list[str]:
    """The HIERARCHY lines of a BVH: the root with six channels, every other joint three (six with
    ``positions_everywhere``), lengths as the skeleton has them."""
    n_joints = skeleton.n_joints
    orders = skeleton.rotation_orders or (_DEFAULT_ORDER,) * n_joints
    children = [[] for _ in skeleton.names]
    for i, p in enumerate(skeleton.parents[1:], start=1):
        children[p].append(i)
    for i in range(n_joints, len(skeleton.names)):
        p = skeleton.parents[i]
        if any(c < n_joints for c in children[p]) or len(children[p]) > 1:
            raise SkeletonError(f"site {skeleton.names[i]!r} can only be written as the single End Site of a leaf joint")

    out = ["HIERARCHY"]

    def axes(order):
        return " ".join(f"{a}rotation" for a in order)

    stack = [(0, 0, "open")]
    while stack:
        i, depth, what = stack.pop()
        pad = "\t" * depth
        if what == "close":
            out.append(pad + "}")
            continue
        x, y, z = skeleton.offsets[i]
        if i >= n_joints:
            out += [pad + "End Site", pad + "{", f"{pad}\tOFFSET {x:.6f} {y:.6f} {z:.6f}", pad + "}"]
            continue
        out += [pad + ("ROOT " if i == 0 else "JOINT ") + skeleton.names[i], pad + "{", f"{pad}\tOFFSET {x:.6f} {y:.6f} {z:.6f}"]
        six = i == 0 or positions_everywhere
        out.append(f"{pad}\tCHANNELS {6 if six else 3} {'Xposition Yposition Zposition ' if six else ''}{axes(orders[i])}")
        stack.append((i, depth, "close"))
        stack.extend((c, depth + 1, "open") for c in reversed(children[i]))
    return out


def bvh_frame_lines(skeleton: Skeleton, rotations, root_positions, positions_everywhere: bool = False) -> str:
    """The MOTION block's frame lines for ``rotations (n, J, 4)`` and ``root_positions (n, 3)``; with
    ``positions_everywhere`` every joint's position channels hold its offset."""
    rotations = np.asarray(rotations, dtype=np.float64)
    orders = skeleton.rotation_orders or (_DEFAULT_ORDER,) * skeleton.n_joints
    columns = []
    for i in range(skeleton.n_joints):
        if i == 0:
            columns.append(np.asarray(root_positions, dtype=np.float64))
        elif positions_everywhere:
            columns.append(np.tile(skeleton.offsets[i], (len(rotations), 1)))
        columns.append(quat_to_euler(rotations[:, i], orders[i]))
    buffer = io.StringIO()
    np.savetxt(buffer, np.concatenate(columns, axis=1), fmt="%.6f")
    return buffer.getvalue()


def write_bvh(
    path,
    skeleton: Skeleton,
    rotations,
    root_positions,
    fps: float,
    *,
    names=None,
    orders=None,
    positions_everywhere: bool = False,
    unit: str = "cm",
    up: str = "+Y",
) -> None:
    """Write a BVH; by default in centimetres, +Y up, six channels on the root and three rotations on
    every other joint, each joint in its own channel order.

    The options write the same motion as other exporters would: ``names`` renames points (own name →
    written name), ``orders`` gives every joint's Euler channel order, ``positions_everywhere`` puts
    position channels on every joint, ``unit`` is the written length unit (`UNITS`) and ``up`` the
    written up axis (`UP_AXES`). Reading it back with that unit and up axis gives the same positions.
    """
    if unit not in UNITS or up not in UP_AXES:
        raise MotionFileError(
            path, f"unit must be one of {', '.join(UNITS)} and up one of {', '.join(UP_AXES)}; got {unit!r}, {up!r}"
        )
    skeleton, rotations, root_positions = turned(skeleton, rotations, root_positions, quat_conj(np.array(UP_AXES[up])))
    skeleton = replace(
        skeleton,
        names=tuple((names or {}).get(n, n) for n in skeleton.names),
        aliases={},
        offsets=skeleton.offsets / UNITS[unit],
        rotation_orders=tuple(orders) if orders else skeleton.rotation_orders,
    )
    out = bvh_hierarchy(skeleton, positions_everywhere) + ["MOTION", f"Frames: {len(rotations)}", f"Frame Time: {1.0 / fps:.8f}"]
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(out) + "\n" + bvh_frame_lines(skeleton, rotations, root_positions / UNITS[unit], positions_everywhere))
