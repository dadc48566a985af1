"""Skeletons: a tree of rotating joints plus fixed sites, and the common joint names every part agrees on.

A skeleton has ``P`` points. The first ``J`` are joints, each with a local rotation; the rest are sites
(a BVH End Site, the DeepMimic wrists), fixed points that ride on their parent joint. Point 0 is the root.
Offsets are in centimetres, in the parent's frame, with the rest pose the identity rotation everywhere.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .errors import SkeletonError
from .fk import forward_kinematics

COMMON_NAMES = ("root", "right_shoulder", "right_hand", "left_hand", "right_foot", "left_foot", "head")

# Candidate own names for each common name, normalised (lower case, letters and digits only, any
# namespace such as "mixamorig:" stripped), most specific first. "{s}" is "right" or "left", "{c}" its
# initial: CMU and Mixamo call the upper-arm joint "RightArm", Xsens "RightUpperArm", OptiTrack "RUArm".
_CANDIDATES = {
    "shoulder": ("{s}arm", "{s}upperarm", "{c}uarm", "{c}humerus", "{s}humerus", "{c}shoulder", "{s}shoulder"),
    "hand": ("{s}hand", "{s}wrist", "{c}hand", "{c}wrist", "{s}wristend", "{s}forearmend", "{s}elbowend"),
    "foot": ("{s}foot", "{s}ankle", "{c}foot", "{c}ankle", "{s}ankleend"),
    "head": ("head", "headend", "neckend", "neck1", "neck"),
}


def normalise_name(name: str) -> str:
    """Lower case, letters and digits only, without a namespace prefix ("mixamorig:RightArm" → "rightarm")."""
    return re.sub(r"[^a-z0-9]", "", name.rsplit(":", 1)[-1].lower())


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint tree with fixed sites; offsets in cm in the parent frame.

    Parameters
    ----------
    names : point names, joints first, then sites
    parents : parent index of each point, -1 for the root; parents come before children
    offsets : ``(P, 3)`` offset of each point from its parent, cm
    n_joints : how many of the points are rotating joints
    rotation_orders : per joint, the Euler sequence its source used (kept for writing BVH back)
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    n_joints: int
    rotation_orders: tuple[str, ...] | None = None
    aliases: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        p = len(self.names)
        offsets = np.asarray(self.offsets, dtype=np.float64)
        if offsets.shape != (p, 3) or len(self.parents) != p:
            raise ValueError(f"skeleton of {p} points needs {p} parents and offsets (P, 3), got {len(self.parents)} and {offsets.shape}")
        if not 1 <= self.n_joints <= p or self.parents[0] != -1:
            raise ValueError("point 0 must be the root joint")
        for i, parent in enumerate(self.parents[1:], start=1):
            if not 0 <= parent < min(i, self.n_joints):
                raise ValueError(f"point {self.names[i]!r}: parent {parent} must be an earlier joint")
        if len(set(self.names)) != p:
            twice = sorted({n for n in self.names if self.names.count(n) > 1})
            raise ValueError(f"point names must be unique; more than one is called {', '.join(map(repr, twice))}")
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "aliases", {**self._find_common_names(), **self.aliases})

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.names[: self.n_joints]

    @property
    def site_names(self) -> tuple[str, ...]:
        return self.names[self.n_joints :]

    def index(self, name: str, joint_only: bool = False) -> int:
        """Index of a point given its own name or a common name; `SkeletonError` lists what exists."""
        own = self.aliases.get(name, name)
        if own in self.names:
            i = self.names.index(own)
            if joint_only and i >= self.n_joints:
                raise SkeletonError(
                    f"{name!r} is a fixed site, not a rotating joint; joints: {', '.join(self.joint_names)}"
                )
            return i
        common = ", ".join(f"{k} ({v})" for k, v in self.aliases.items())
        raise SkeletonError(
            f"no joint {name!r} in this skeleton; joints: {', '.join(self.names)}; common names: {common or 'none'}"
        )

    def _find_common_names(self) -> dict[str, str]:
        normal = [(normalise_name(n), n) for n in self.names]

        def lookup(pattern):  # an exact match, else a name that ends with it ("character1rightarm")
            for match in (str.__eq__, str.endswith):
                for norm, own in normal:
                    if match(norm, pattern):
                        return own
            return None

        found = {"root": self.names[0]}
        for common in COMMON_NAMES[1:]:
            side, _, part = common.rpartition("_")
            for pattern in _CANDIDATES[part]:
                own = lookup(pattern.format(s=side, c=side[:1]))
                if own is not None:
                    found[common] = own
                    break
        return found

    def mirror_pairs(self) -> np.ndarray:
        """Permutation of points that swaps every left point with its right twin (by name)."""
        lookup = {normalise_name(n): i for i, n in enumerate(self.names)}
        perm = np.arange(len(self.names))
        for n, i in lookup.items():
            if "left" in n or "right" in n:
                twin = n.replace("left", "#").replace("right", "left").replace("#", "right")
            elif n[:1] in ("l", "r"):  # CMU's "lhumerus", OptiTrack's "LUArm"
                twin = {"l": "r", "r": "l"}[n[0]] + n[1:]
            else:
                continue
            perm[i] = lookup.get(twin, i)
        if (perm == np.arange(len(perm))).all():
            raise SkeletonError(f"no left/right joint pairs found to mirror; joints: {', '.join(self.names)}")
        return perm

    def lateral_axis(self) -> int:
        """The world axis (0, 1, 2) along which left and right twins lie apart in the rest pose."""
        perm = self.mirror_pairs()
        rest = forward_kinematics(np.tile([1.0, 0, 0, 0], (self.n_joints, 1)), self.offsets, self.parents)
        return int(np.abs(rest - rest[perm]).sum(0).argmax())
