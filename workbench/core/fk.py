"""Forward kinematics: local joint rotations → point positions relative to the root, in world axes.

Pure functions over torch tensors (NumPy accepted), so that the model's position loss and the motion
data use the same code. The root joint's rotation applies; its translation does not (DESIGN.md).
"""

from __future__ import annotations

import functools

import torch

from .quat import _numpy_or_torch, quat_mul, quat_rotate

__all__ = ["forward_kinematics", "forward_kinematics_with_rotations"]


@_numpy_or_torch
def forward_kinematics_with_rotations(rotations, offsets, parents):
    """Positions ``(..., P, 3)`` and global joint rotations ``(..., J, 4)``.

    Parameters
    ----------
    rotations : ``(..., J, 4)`` local unit quaternions of the joints
    offsets : ``(P, 3)`` offsets from the parent, P ≥ J; points J.. are fixed sites without rotation
    parents : ``P`` parent indices, -1 for the root, each parent before its children

    Examples
    --------
    >>> import numpy as np
    >>> rot = np.array([[[1.0, 0, 0, 0], [0.7071068, 0, 0, 0.7071068]]])
    >>> forward_kinematics(rot, np.array([[0.0, 0, 0], [0, 10, 0], [0, 10, 0]]), [-1, 0, 1]).round(3)
    array([[[  0.,   0.,   0.],
            [  0.,  10.,   0.],
            [-10.,  10.,   0.]]])
    """
    n_joints = rotations.shape[-2]
    offsets = torch.as_tensor(offsets, dtype=rotations.dtype)
    if offsets.dim() != 2 or offsets.shape[-1] != 3 or offsets.shape[0] < n_joints or len(parents) != offsets.shape[0]:
        raise ValueError(
            f"offsets must be (P, 3) with P >= {n_joints} joints and one parent each, "
            f"got offsets {tuple(offsets.shape)} and {len(parents)} parents"
        )
    plan = _plan(tuple(int(p) for p in parents), n_joints, str(rotations.device))
    batch = rotations.shape[:-2]
    pos = rotations.new_zeros(batch + (offsets.shape[0], 3))
    glob = rotations.new_empty(batch + (n_joints, 4))
    glob[..., 0, :] = rotations[..., 0, :]
    # all points of one depth in the tree at once: a few batched steps instead of one per point
    for points, joints, parents_of_points, parents_of_joints in plan.levels:
        parent_rot = glob.index_select(-2, parents_of_points)
        moved = pos.index_select(-2, parents_of_points) + quat_rotate(parent_rot, offsets[points])
        pos = pos.index_copy(-2, points, moved)
        if len(joints):
            turned = quat_mul(glob.index_select(-2, parents_of_joints), rotations.index_select(-2, joints))
            glob = glob.index_copy(-2, joints, turned)
    return pos, glob


class _Plan:
    """The points grouped by depth in the tree: each level's points, joints and their parents."""

    def __init__(self, parents: tuple, n_joints: int, device: str):
        depth = [0] * len(parents)
        for i in range(1, len(parents)):
            depth[i] = depth[parents[i]] + 1
        self.levels = []
        for d in range(1, max(depth) + 1):
            points = [i for i in range(len(parents)) if depth[i] == d]
            joints = [i for i in points if i < n_joints]
            index = [points, joints, [parents[i] for i in points], [parents[i] for i in joints]]
            self.levels.append(tuple(torch.tensor(i, dtype=torch.long, device=device) for i in index))


@functools.lru_cache(maxsize=64)
def _plan(parents: tuple, n_joints: int, device: str) -> _Plan:
    return _Plan(parents, n_joints, device)


def forward_kinematics(rotations, offsets, parents):
    """Point positions ``(..., P, 3)`` relative to the root; see `forward_kinematics_with_rotations`."""
    return forward_kinematics_with_rotations(rotations, offsets, parents)[0]
