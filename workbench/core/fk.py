"""Forward kinematics: local joint rotations → point positions relative to the root, in world axes.

Pure functions over torch tensors (NumPy accepted), so that the model's position loss and the motion
data use the same code. The root joint's rotation applies; its translation does not (DESIGN.md).
"""

from __future__ import annotations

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
    glob = [rotations[..., 0, :]]
    pos = [torch.zeros(rotations.shape[:-2] + (3,), dtype=rotations.dtype)]
    for i in range(1, offsets.shape[0]):
        p = int(parents[i])
        pos.append(pos[p] + quat_rotate(glob[p], offsets[i]))
        if i < n_joints:
            glob.append(quat_mul(glob[p], rotations[..., i, :]))
    return torch.stack(pos, dim=-2), torch.stack(glob, dim=-2)


def forward_kinematics(rotations, offsets, parents):
    """Point positions ``(..., P, 3)`` relative to the root; see `forward_kinematics_with_rotations`."""
    return forward_kinematics_with_rotations(rotations, offsets, parents)[0]
