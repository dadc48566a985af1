"""Skeletons: a tree of rotating joints plus fixed sites, and the common names of their roles.

A skeleton has ``P`` points. The first ``J`` are joints, each with a local rotation; the rest are sites
(a BVH End Site, the DeepMimic wrists), fixed points that ride on their parent joint. Point 0 is the root.
Offsets are in centimetres, in the parent's frame, with the rest pose the identity rotation everywhere.
``aliases`` maps common names (``right_hand``, ``left_knee``, ``head``: the roles of `workbench.core.roles`,
found by `load_motion` from the body) to the skeleton's own names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SkeletonError
from ..fk import forward_kinematics
from .roles import side_and_key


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
    aliases : common name → own name (`Roles.aliases`)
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
            raise SkeletonError(
                f"skeleton of {p} points needs {p} parents and offsets (P, 3), got {len(self.parents)} and {offsets.shape}"
            )
        if not 1 <= self.n_joints <= p or self.parents[0] != -1:
            raise SkeletonError(
                f"point 0 must be the root joint (parent -1) and n_joints between 1 and {p}, "
                f"got parent {self.parents[0] if self.parents else None!r} and n_joints {self.n_joints!r}"
            )
        for i, parent in enumerate(self.parents[1:], start=1):
            if not 0 <= parent < min(i, self.n_joints):
                raise SkeletonError(f"point {self.names[i]!r}: parent {parent} must be an earlier joint")
        if len(set(self.names)) != p:
            twice = sorted({n for n in self.names if self.names.count(n) > 1})
            raise SkeletonError(f"point names must be unique; more than one is called {', '.join(map(repr, twice))}")
        object.__setattr__(self, "offsets", offsets)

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
                raise SkeletonError(f"{name!r} is a fixed site, not a rotating joint; joints: {', '.join(self.joint_names)}")
            return i
        common = ", ".join(f"{k} ({v})" for k, v in self.aliases.items())
        raise SkeletonError(
            f"no joint {name!r} in this skeleton; joints: {', '.join(self.names)}; common names: {common or 'none'}"
        )

    def mirror_pairs(self) -> np.ndarray:
        """Permutation of points that swaps every left point with its right twin: the left and right
        roles, the points above them up to where the two sides meet and below them child by child, and
        then any other point by its name with the side mark swapped ("LThumb" and "RThumb")."""
        perm = np.arange(len(self.names))
        children = [[] for _ in self.names]
        for i, p in enumerate(self.parents[1:], start=1):
            children[p].append(i)

        def pair(a, b):
            perm[a], perm[b] = b, a
            if len(children[a]) == len(children[b]):
                for x, y in zip(children[a], children[b]):
                    if perm[x] == x and perm[y] == y:
                        pair(x, y)

        for role, own in self.aliases.items():
            twin = self.aliases.get("right_" + role.removeprefix("left_"))
            if not role.startswith("left_") or twin is None:
                continue
            a, b = self.names.index(own), self.names.index(twin)
            while a != b and perm[a] == a and perm[b] == b:
                pair(a, b)
                a, b = self.parents[a], self.parents[b]
        sided = {side_and_key(n): i for i, n in enumerate(self.names) if perm[i] == i}
        for (side, key), i in sided.items():
            j = sided.get(("right", key)) if side == "left" else None
            if j is not None:
                perm[i], perm[j] = j, i
        if (perm == np.arange(len(perm))).all():
            raise SkeletonError(f"no left/right joint pairs found to mirror; joints: {', '.join(self.names)}")
        return perm

    def limb(self, point: int) -> tuple[int, ...]:
        """The points of the limb that ``point`` belongs to: from the joint just below the nearest branching
        (where the limb leaves the chest or the pelvis) down to its ends, so that an arm is the shoulder,
        elbow and hand whether the hand or the shoulder is held."""
        children = np.bincount(np.asarray(self.parents[1:]), minlength=len(self.names))
        top = point
        while self.parents[top] >= 0 and children[self.parents[top]] == 1:
            top = self.parents[top]
        inside = [top]
        for i in range(top + 1, len(self.names)):
            if self.parents[i] in inside:
                inside.append(i)
        return tuple(inside)

    def rest_positions(self) -> np.ndarray:
        """Every point's position ``(P, 3)`` in the rest pose, where every rotation is the identity."""
        return forward_kinematics(np.tile([1.0, 0, 0, 0], (self.n_joints, 1)), self.offsets, self.parents)

    def lateral_axis(self) -> int:
        """The world axis (0, 1, 2) along which left and right twins lie apart in the rest pose."""
        rest = self.rest_positions()
        return int(np.abs(rest - rest[self.mirror_pairs()]).sum(0).argmax())
