"""The one motion type, and loading it from BVH files, DeepMimic files and bundled clip names."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ArrayError, ControlError, MotionFileError
from ..fk import forward_kinematics
from ..quat import quat_make_continuous, quat_mirror, quat_slerp_shortest
from . import bvh, deepmimic
from .roles import Roles, body_height, find_roles
from .skeleton import Skeleton

#: the frame rate the model, the engine and the instrument run at
FPS = 50.0


@dataclass(frozen=True, eq=False)
class Motion:
    """A recording: local joint rotations over time, the root's path, and where it came from.

    ``rotations (T, J, 4)`` are unit quaternions (w, x, y, z), local to the parent, made sign-continuous
    over time; ``root_positions (T, 3)`` in cm, world axes, +Y up. ``unit`` and ``up`` are the length
    unit and up axis of the source file (everything here is already in cm and +Y up); ``source_fps`` its
    frame rate; ``roles`` the role table `load_motion` found (the skeleton's aliases come from it).
    """

    skeleton: Skeleton
    rotations: np.ndarray
    root_positions: np.ndarray
    fps: float
    source: str = ""
    unit: str = "cm"
    source_fps: float | None = None
    up: str = "+Y"
    roles: Roles | None = None

    def __post_init__(self):
        rot = np.asarray(self.rotations, dtype=np.float64)
        root = np.asarray(self.root_positions, dtype=np.float64)
        t, j = len(rot), self.skeleton.n_joints
        which = f"motion {self.source!r}" if self.source else "a motion"
        if rot.shape != (t, j, 4) or root.shape != (t, 3) or t < 1:
            raise ArrayError(
                f"{which} of {j} joints needs rotations (T, {j}, 4) and root_positions (T, 3) with T >= 1, "
                f"got {rot.shape} and {root.shape}"
            )
        if not (np.isfinite(rot).all() and np.isfinite(root).all()):
            name, values = ("rotations", rot) if not np.isfinite(rot).all() else ("root_positions", root)
            frame = int((~np.isfinite(values)).reshape(t, -1).any(1).argmax())
            raise ArrayError(f"{which}: {name} must be finite, frame {frame} is not")
        norm = np.sqrt(np.einsum("...i,...i->...", rot, rot))[..., None]
        if (norm < 1e-6).any():
            frame, joint = np.argwhere(norm[..., 0] < 1e-6)[0]
            raise ArrayError(f"{which}: rotations hold a zero-length quaternion (frame {frame}, joint {joint})")
        object.__setattr__(self, "rotations", quat_make_continuous(rot / norm))
        object.__setattr__(self, "root_positions", root)
        if self.source_fps is None:
            object.__setattr__(self, "source_fps", float(self.fps))

    @property
    def n_frames(self) -> int:
        return len(self.rotations)

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return (self.n_frames - 1) / self.fps

    def positions(self, world: bool = False) -> np.ndarray:
        """Point positions ``(T, P, 3)`` in cm: relative to the root in world axes, or in the world."""
        pos = forward_kinematics(self.rotations, self.skeleton.offsets, self.skeleton.parents)
        return pos + self.root_positions[:, None] if world else pos

    def resampled(self, fps: float = FPS) -> "Motion":
        """The same motion at another frame rate, sampled by time (itself when the rate is already that)."""
        if np.isclose(fps, self.fps, rtol=1e-5):
            return self
        times = np.arange(self.n_frames) / self.fps
        rotations, root = resample_by_time(times, self.rotations, self.root_positions, fps)
        return replace(self, rotations=rotations, root_positions=root, fps=float(fps))

    def mirrored(self) -> "Motion":
        """Left and right swapped, as in a mirror (data augmentation); exact for symmetric skeletons."""
        perm = self.skeleton.mirror_pairs()[: self.skeleton.n_joints]
        axis = self.skeleton.lateral_axis()
        root = self.root_positions.copy()
        root[:, axis] *= -1
        return replace(
            self, rotations=quat_mirror(self.rotations[:, perm], axis), root_positions=root, source=f"{self.source} (mirrored)"
        )

    def __repr__(self):
        return f"Motion({self.source!r}, {self.n_frames} frames at {self.fps:g} fps, {self.skeleton.n_joints} joints)"


def windows(rotations: np.ndarray, seq_len: int, stride: int = 1) -> np.ndarray:
    """All windows ``(N, L, J, 4)`` of ``seq_len`` consecutive frames, ``stride`` apart."""
    starts = np.arange(0, len(rotations) - seq_len + 1, stride)
    return rotations[starts[:, None] + np.arange(seq_len)] if len(starts) else np.empty((0, seq_len) + rotations.shape[1:])


def resample_by_time(times, rotations, root_positions, fps: float):
    """Sample frames given at ``times (T,)`` seconds every ``1/fps`` s: SLERP rotations, lerp positions."""
    times = np.asarray(times, dtype=np.float64)
    if not fps > 0:
        raise ControlError(f"fps must be positive, got {fps!r}")
    new_times = np.arange(0.0, times[-1] - times[0] + 1e-9, 1.0 / fps) + times[0]
    upper = np.clip(np.searchsorted(times, new_times, side="right"), 1, max(len(times) - 1, 1))
    lower = upper - 1
    if len(times) == 1:
        return rotations[:1].copy(), root_positions[:1].copy()
    span = times[upper] - times[lower]
    alpha = np.clip((new_times - times[lower]) / span, 0.0, 1.0)
    rot = quat_slerp_shortest(rotations[lower], rotations[upper], alpha[:, None])
    root = root_positions[lower] + alpha[:, None] * (root_positions[upper] - root_positions[lower])
    return rot, root


def load_motion(source, fps: float | None = FPS, unit: str = "auto", up: str = "auto", roles=None) -> Motion:
    """Load a motion from a ``.bvh`` file, a DeepMimic ``.txt`` file or a bundled name (``deepmimic:dance_a``).

    The skeleton's roles (which joint is the right hand, the left knee...) are found from the body
    (`find_roles`), the names only confirming; a BVH file's unit comes from the body's size along its
    bones and its up axis from its poses, and it is turned to +Y up: whatever the file, the motion comes
    out in the units and axes the rest of the workbench agrees on.

    Parameters
    ----------
    source : str or path
        A ``.bvh`` file, a DeepMimic ``.txt`` (or ``.json``) clip, or a bundled clip's name
        (``deepmimic:dance_a``, ``deepmimic:dance_b``).
    fps : float or None
        Resample to this frame rate, by time (SLERP), never by frame index; None keeps the source's frames.
    unit : str
        Length unit of a BVH file (one of `bvh.UNITS`: ``m``, ``cm``, ``mm``, ``inch``, ``ft``, ``cmu``),
        or ``auto`` to find it from the body's size.
    up : str
        Up axis of a BVH file (``+Y``, ``+Z``, ``-Z``, ``+X``, ``-X``, ``-Y``), or ``auto`` to find it
        from the poses.
    roles : dict, str, path or None
        Role → own joint name (``{"right_hand": "Hand_R"}``) or the path of a JSON role file of them,
        overriding what the body says.

    Returns
    -------
    Motion
        Local unit quaternions, root positions in cm, +Y up, at ``fps``; the skeleton's aliases map the
        common names onto its own, and ``source`` is ``source`` as given. A file that cannot be read is
        a `MotionFileError` naming it (and the line, where there is one).

    Examples
    --------
    >>> motion = load_motion("deepmimic:dance_a")
    >>> motion.fps, motion.skeleton.index("right_hand") > 0
    (50.0, True)
    """
    name = str(source)
    if name.startswith(deepmimic.PREFIX):
        return _humanoid_motion(deepmimic.read_clip(name), name, fps, roles)
    path = Path(source)
    if not path.is_file():
        raise MotionFileError(path, "no such file")
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        if unit != "auto" and unit not in bvh.UNITS:
            raise MotionFileError(path, f"unit {unit!r} not known; choose one of {', '.join(bvh.UNITS)} or 'auto'")
        if up != "auto" and up not in bvh.UP_AXES:
            raise MotionFileError(path, f"up axis {up!r} not known; choose one of {', '.join(bvh.UP_AXES)} or 'auto'")
        data = bvh.read_bvh(path)
        skeleton, rotations, root = data["skeleton"], data["rotations"], data["root_positions"]
        found = find_roles(skeleton, rotations, roles, up=None if up == "auto" else up, source=name)
        skeleton, rotations, root = bvh.turned(skeleton, rotations, root, bvh.UP_AXES[found.up])
        if unit == "auto":
            unit = bvh.unit_for_height(body_height(skeleton, found.joints))
        scale = bvh.UNITS[unit]
        skeleton = replace(skeleton, offsets=skeleton.offsets * scale, aliases=found.aliases())
        motion = Motion(skeleton, rotations, root * scale, data["fps"], name, unit, up=found.up, roles=found)
        return motion if fps is None else motion.resampled(fps)
    if suffix in (".txt", ".json"):
        return _humanoid_motion(deepmimic.read_deepmimic(path), name, fps, roles)
    raise MotionFileError(path, f"unknown motion format {suffix or '(no suffix)'!r}; expected .bvh or a DeepMimic .txt")


def _humanoid_motion(data: dict, name: str, fps: float | None, roles) -> Motion:
    """A DeepMimic clip as `deepmimic.read_deepmimic` gives it, resampled by its own frame times."""
    times = data["times"]
    source_fps = (len(times) - 1) / times[-1] if len(times) > 1 else FPS
    rotations, root = data["rotations"], data["root_positions"]
    found = find_roles(data["skeleton"], rotations, roles, up="+Y", source=name)
    skeleton = replace(data["skeleton"], aliases=found.aliases())
    if fps is not None:
        rotations, root = resample_by_time(times, quat_make_continuous(rotations), root, fps)
    return Motion(skeleton, rotations, root, fps or source_fps, name, "m", source_fps, roles=found)


def save_bvh(motion: Motion, path, **options) -> None:
    """Write a motion as a BVH file that standard readers accept: centimetres and +Y up unless
    ``options`` (those of `bvh.write_bvh`: names, orders, positions_everywhere, unit, up) say otherwise."""
    bvh.write_bvh(path, motion.skeleton, motion.rotations, motion.root_positions, motion.fps, **options)
