"""DeepMimic humanoid clips: the dance that travels with the workbench, the others read from pybullet_data.

A clip is JSON ``{"Loop", "Frames"}``; each frame is 44 floats: the time to the next frame, root
position (m, +Y up), root rotation (w, x, y, z), then the joints of `FRAME_LAYOUT`: spherical joints as
quaternions, knees and elbows as one angle (radians) about their URDF axis (local +Z). The skeleton comes
from ``humanoid/humanoid.urdf``, scaled by 0.25 as DeepMimic does. Clips: DeepMimic, Peng et al. 2018.

The two dance clips that the shipped model plays (`DANCE_CLIPS`) and the humanoid skeleton are carried in
`DANCE_FILE`, converted from pybullet_data by `write_dance_file` (``puppeteer convert-clips``; its
provenance is ``workbench/data/README.md``), so that playing needs no pybullet: it has wheels for Linux
with Python 3.10 and 3.11 only. The other clips need the ``[clips]`` extra (docs/design.md §1).
"""

from __future__ import annotations

import functools
import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

from ..errors import MotionFileError, NotInstalledError
from ..quat import quat_from_axis_angle
from .skeleton import Skeleton

URDF_SCALE = 0.25
#: (joint, number of values) after the root, in the order the 44-float frame stores them
FRAME_LAYOUT = (
    ("chest", 4), ("neck", 4),
    ("right_hip", 4), ("right_knee", 1), ("right_ankle", 4), ("right_shoulder", 4), ("right_elbow", 1),
    ("left_hip", 4), ("left_knee", 1), ("left_ankle", 4), ("left_shoulder", 4), ("left_elbow", 1),
)  # fmt: skip
FRAME_WIDTH = 1 + 3 + 4 + sum(n for _, n in FRAME_LAYOUT)
PREFIX = "deepmimic:"
#: the clips the default workbench, its notebooks and the paper's experiments play, carried in `DANCE_FILE`
DANCE_CLIPS = ("dance_a", "dance_b")
DANCE_FILE = Path(__file__).parents[2] / "data" / "deepmimic_dance.npz"
#: what `DANCE_FILE` says of itself, checked when it is read
DANCE_FORMAT = "workbench DeepMimic clips 1"
RESTORE = (
    "reinstall the workbench (in a clone: git checkout workbench/data), or write it again from pybullet's data "
    "with `puppeteer convert-clips`"
)


def pybullet_data_path() -> Path | None:
    """The installed ``pybullet_data`` folder, or None where the ``[clips]`` extra is not installed."""
    try:
        import pybullet_data
    except ImportError:
        return None
    return Path(pybullet_data.getDataPath())


def pybullet_clips() -> dict[str, Path]:
    """The humanoid clips in ``pybullet_data`` (``dance_a``, ``walker/turn_left0``, ...) and their files."""
    data = pybullet_data_path()
    if data is None:
        return {}
    motions = data / "data" / "motions"
    clips = {p.stem.removeprefix("humanoid3d_"): p for p in sorted(motions.glob("humanoid3d_*.txt"))}
    clips.update({f"walker/{p.stem}": p for p in sorted((motions / "walker").glob("*.txt"))})
    return clips


def bundled_clips() -> list[str]:
    """Every clip name `load_motion` takes after ``deepmimic:``: the dance, and pybullet_data's where installed."""
    return list(dict.fromkeys([*DANCE_CLIPS, *pybullet_clips()]))


def expand_all(sources) -> list:
    """Sources with ``deepmimic:all`` replaced by the names of every clip of pybullet_data."""
    out = []
    for source in sources:
        if source == PREFIX + "all" and pybullet_data_path() is None:
            raise NotInstalledError(f"{PREFIX}all (every clip of pybullet's data)", "pybullet", "clips")
        out += [PREFIX + c for c in bundled_clips()] if source == PREFIX + "all" else [source]
    return out


def read_clip(name: str) -> dict:
    """A clip given as ``deepmimic:dance_a`` or ``dance_a``, as `read_deepmimic` returns it.

    The dance comes from `DANCE_FILE`; any other clip from pybullet_data, or a `NotInstalledError` that
    says which extra to install."""
    key = name.removeprefix(PREFIX)
    if key in DANCE_CLIPS:
        return {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in read_dance_file(DANCE_FILE)[1][key].items()}
    clips = pybullet_clips()
    if key in clips:
        return read_deepmimic(clips[key])
    if pybullet_data_path() is None:
        raise NotInstalledError(
            f"{PREFIX}{key} (the DeepMimic clips other than {' and '.join(DANCE_CLIPS)} are read from pybullet's data)",
            "pybullet",
            "clips",
        )
    raise MotionFileError(
        PREFIX + key, f"no bundled clip of that name; bundled: {', '.join(PREFIX + c for c in bundled_clips())}"
    )


def humanoid_skeleton(urdf_path=None) -> tuple[Skeleton, dict[str, np.ndarray]]:
    """The humanoid skeleton, in cm, and the axis of each revolute joint: from a URDF, else `DANCE_FILE`'s."""
    return read_dance_file(DANCE_FILE)[0] if urdf_path is None else skeleton_from_urdf(str(urdf_path))


@functools.lru_cache(maxsize=None)
def skeleton_from_urdf(urdf_path: str) -> tuple[Skeleton, dict[str, np.ndarray]]:
    """The humanoid skeleton from its URDF, in cm, and the axis of each revolute joint.

    Joints are ordered depth first, as a BVH file would hold them. Fixed URDF joints (the wrists) become
    sites; each leaf link with a collision shape and no fixed child gets a site at the shape's centre
    (``neck_end``: the head; ``right_ankle_end``: the middle of the foot).
    """
    path = Path(urdf_path)
    try:
        root = ET.fromstring(path.read_bytes().rstrip(b"\0\r\n \t"))
    except (OSError, ET.ParseError) as exc:
        raise MotionFileError(path, f"cannot read the humanoid URDF: {exc}") from None

    def xyz(element, attr="xyz"):
        return np.array([float(v) for v in element.get(attr, "0 0 0").split()])

    children, kind, offset, axis = {}, {}, {}, {}
    for joint in root.iter("joint"):
        parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
        if parent == "base":  # the fixed joint from the world to the root link
            continue
        children.setdefault(parent, []).append(child)
        kind[child] = joint.get("type")
        offset[child] = xyz(joint.find("origin")) * URDF_SCALE * 100.0
        if joint.get("type") == "revolute":
            axis[child] = xyz(joint.find("axis"))
    shape_centre = {}
    for link in root.iter("link"):
        origin = link.find("collision/origin")
        if origin is not None and not children.get(link.get("name")):
            shape_centre[link.get("name")] = xyz(origin) * URDF_SCALE * 100.0

    joints, sites = [("root", -1, np.zeros(3))], []
    stack = [(c, 0) for c in reversed(children.get("root", []))]
    while stack:
        name, parent = stack.pop()
        if kind[name] == "fixed":
            sites.append((name, parent, offset[name]))
            continue
        joints.append((name, parent, offset[name]))
        here = len(joints) - 1
        kids = children.get(name, [])
        if not kids and name in shape_centre:
            sites.append((f"{name}_end", here, shape_centre[name]))
        stack.extend((c, here) for c in reversed(kids))
    points = joints + sites
    skeleton = Skeleton(
        names=tuple(p[0] for p in points),
        parents=tuple(p[1] for p in points),
        offsets=np.array([p[2] for p in points]),
        n_joints=len(joints),
    )
    return skeleton, axis


def read_deepmimic(path, humanoid=None):
    """Read a DeepMimic clip at its own frame times, on ``humanoid`` (a `humanoid_skeleton`; by default
    `DANCE_FILE`'s).

    Returns
    -------
    dict with ``skeleton``, ``rotations (T, J, 4)``, ``root_positions (T, 3)`` in cm and ``times (T,)`` in s.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_bytes().rstrip(b"\0"))
    except OSError as exc:
        raise MotionFileError(path, f"cannot read: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MotionFileError(path, f"not DeepMimic JSON: {getattr(exc, 'msg', exc)}", getattr(exc, "lineno", None)) from None
    frames = data.get("Frames") if isinstance(data, dict) else None
    if not isinstance(frames, list) or not frames:
        raise MotionFileError(path, "expected a JSON object with a non-empty list 'Frames'")
    for k, frame in enumerate(frames):
        if not isinstance(frame, list) or len(frame) != FRAME_WIDTH:
            got = len(frame) if isinstance(frame, list) else type(frame).__name__
            raise MotionFileError(path, f"'Frames'[{k}] must hold {FRAME_WIDTH} numbers, found {got}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in frame):
            raise MotionFileError(path, f"'Frames'[{k}] holds a value that is not a number")
    values = np.array(frames, dtype=np.float64)
    if not np.isfinite(values).all():
        raise MotionFileError(path, f"'Frames'[{int((~np.isfinite(values)).any(1).argmax())}] holds NaN or infinity")
    durations = values[:, 0]
    if (durations[:-1] <= 0).any():
        raise MotionFileError(
            path, f"'Frames'[{int((durations[:-1] <= 0).argmax())}]: the time to the next frame must be positive"
        )

    skeleton, axes = humanoid or humanoid_skeleton()
    rotations = np.zeros((len(values), skeleton.n_joints, 4))
    column = 4
    quats = [(0, values[:, column : column + 4])]
    column += 4
    for name, width in FRAME_LAYOUT:
        block = values[:, column : column + width]
        column += width
        if width == 1:
            block = quat_from_axis_angle(np.tile(axes[name], (len(values), 1)), block[:, 0])
        quats.append((skeleton.index(name), block))
    for i, q in quats:
        norm = np.linalg.norm(q, axis=1)
        if (norm < 1e-6).any():
            k = int((norm < 1e-6).argmax())
            raise MotionFileError(path, f"'Frames'[{k}]: the quaternion of {skeleton.names[i]!r} has zero length")
        rotations[:, i] = q / norm[:, None]
    times = np.concatenate([[0.0], np.cumsum(durations[:-1])])
    return dict(skeleton=skeleton, rotations=rotations, root_positions=values[:, 1:4] * 100.0, times=times)


def write_dance_file(path=DANCE_FILE) -> Path:
    """Convert the dance clips and the humanoid skeleton from the installed pybullet_data into ``path``.

    Each clip is stored as `read_deepmimic` reads it (its own frame times, local rotations, the root's
    path in cm), in float64, so that the dance plays exactly as it does from pybullet's files."""
    data = pybullet_data_path()
    if data is None:
        raise NotInstalledError("converting the dance clips", "pybullet", "clips")
    skeleton, axes = skeleton_from_urdf(str(data / "humanoid" / "humanoid.urdf"))
    clips = pybullet_clips()
    arrays = dict(
        format=np.array(DANCE_FORMAT),
        names=np.array(skeleton.names),
        parents=np.array(skeleton.parents),
        offsets=skeleton.offsets,
        n_joints=np.array(skeleton.n_joints),
        axis_joints=np.array(list(axes)),
        axes=np.array(list(axes.values())),
    )
    for name in DANCE_CLIPS:
        clip = read_deepmimic(clips[name], (skeleton, axes))
        arrays.update({f"{name}.{key}": clip[key] for key in ("times", "rotations", "root_positions")})
    path = Path(path)
    with path.open("wb") as file:
        np.savez_compressed(file, **arrays)
    return path


@functools.lru_cache(maxsize=None)
def read_dance_file(path) -> tuple[tuple[Skeleton, dict[str, np.ndarray]], dict[str, dict]]:
    """The humanoid skeleton with its revolute axes, and each dance clip as `read_deepmimic` returns it."""
    try:
        with np.load(path, allow_pickle=False) as stored:
            arrays = {key: stored[key] for key in stored.files}
        if str(arrays.get("format")) != DANCE_FORMAT:
            raise ValueError(f"not a file of {DANCE_FORMAT!r}")  # internal: caught below, a MotionFileError naming the file
        skeleton = Skeleton(
            names=tuple(str(n) for n in arrays["names"]),
            parents=tuple(int(p) for p in arrays["parents"]),
            offsets=arrays["offsets"],
            n_joints=int(arrays["n_joints"]),
        )
        axes = {str(name): axis for name, axis in zip(arrays["axis_joints"], arrays["axes"])}
        clips = {
            name: dict(skeleton=skeleton, **{key: arrays[f"{name}.{key}"] for key in ("times", "rotations", "root_positions")})
            for name in DANCE_CLIPS
        }
    except FileNotFoundError:
        raise MotionFileError(path, f"the default dance's data file is missing: {RESTORE}") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise MotionFileError(path, f"the default dance's data file is damaged ({exc}): {RESTORE}") from None
    return (skeleton, axes), clips
