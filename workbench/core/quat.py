"""Quaternion maths as batch-first pure functions.

Conventions, stated once: quaternions are ``(..., 4)`` arrays ordered (w, x, y, z), real part first;
the product is Hamilton's; rotations act on column vectors, ``quat_rotate(q, v) = q v q*``. Every
function takes torch tensors (so the model's losses can use it) or NumPy arrays, and returns the same
kind it was given. Euler angles follow ``scipy.spatial.transform.Rotation``: an upper-case sequence
such as ``'XYZ'`` is intrinsic, a lower-case one extrinsic.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import torch
from scipy.spatial.transform import Rotation

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_rotate",
    "quat_from_axis_angle",
    "quat_slerp_shortest",
    "quat_angle",
    "quat_make_continuous",
    "quat_mirror",
    "quat_from_euler",
    "quat_to_euler",
]


def _numpy_or_torch(fn):
    """Let a torch implementation serve NumPy callers: NumPy in, NumPy out."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if not any(isinstance(a, np.ndarray) for a in args):
            return fn(*args, **kwargs)
        converted = [torch.from_numpy(np.ascontiguousarray(a)) if isinstance(a, np.ndarray) else a for a in args]
        out = fn(*converted, **kwargs)
        return tuple(o.numpy() for o in out) if isinstance(out, tuple) else out.numpy()

    return wrapper


def _check_last(x, size, name):
    if x.shape[-1:] != (size,):
        raise ValueError(f"{name} must have shape (..., {size}), got {tuple(x.shape)}")


@_numpy_or_torch
def quat_mul(a, b):
    """Hamilton product ``a b``, shapes ``(..., 4)`` broadcast."""
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        dim=-1,
    )


@_numpy_or_torch
def quat_conj(q):
    """Conjugate (the inverse of a unit quaternion), ``(..., 4)``."""
    _check_last(q, 4, "q")
    return q * q.new_tensor([1.0, -1.0, -1.0, -1.0])


@_numpy_or_torch
def quat_rotate(q, v):
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    _check_last(q, 4, "q")
    _check_last(v, 3, "v")
    u, v = torch.broadcast_tensors(q[..., 1:], v)
    t = 2.0 * _cross(u, v)
    return v + q[..., :1] * t + _cross(u, t)


def _cross(a, b):
    """Cross product over the last axis, written out: torch.linalg.cross's backward is several times slower."""
    ax, ay, az = a.unbind(-1)
    bx, by, bz = b.unbind(-1)
    return torch.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), dim=-1)


@_numpy_or_torch
def quat_from_axis_angle(axis, angle):
    """Unit quaternion of a rotation by ``angle (...)`` radians about unit ``axis (..., 3)``."""
    _check_last(axis, 3, "axis")
    half = torch.as_tensor(angle, dtype=axis.dtype)[..., None] / 2
    shape = torch.broadcast_shapes(half.shape[:-1], axis.shape[:-1])
    return torch.cat((torch.cos(half).expand(shape + (1,)), torch.sin(half) * axis.expand(shape + (3,))), dim=-1)


@_numpy_or_torch
def quat_slerp_shortest(a, b, t):
    """Spherical interpolation from ``a`` to ``b`` at ``t`` in [0, 1], always along the short arc.

    ``a, b (..., 4)`` unit; ``t`` a float or an array broadcastable to ``(...)``.
    """
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    t = torch.as_tensor(t, dtype=a.dtype)[..., None]
    dot = (a * b).sum(-1, keepdim=True)
    b = torch.where(dot < 0, -b, b)
    dot = dot.abs().clamp(max=1.0)
    theta = torch.acos(dot)
    sin_theta = torch.sin(theta)
    close = sin_theta < 1e-6
    safe = torch.where(close, torch.ones_like(sin_theta), sin_theta)
    wa = torch.where(close, 1 - t, torch.sin((1 - t) * theta) / safe)
    wb = torch.where(close, t, torch.sin(t * theta) / safe)
    out = wa * a + wb * b
    return out / out.norm(dim=-1, keepdim=True)


@_numpy_or_torch
def quat_angle(a, b):
    """Angle in radians of the rotation between ``a`` and ``b`` (q and -q are the same rotation)."""
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    d = quat_mul(quat_conj(a), b)  # atan2 stays accurate for tiny angles, where acos of a dot does not
    return 2 * torch.atan2(d[..., 1:].norm(dim=-1), d[..., 0].abs())


@_numpy_or_torch
def quat_make_continuous(q, dim: int = 0):
    """Flip signs along ``dim`` (time) so that consecutive quaternions have a non-negative dot product."""
    _check_last(q, 4, "q")
    dim = dim % (q.dim() - 1)
    n = q.shape[dim]
    if n < 2:
        return q.clone()
    dots = (q.narrow(dim, 1, n - 1) * q.narrow(dim, 0, n - 1)).sum(-1)
    flips = torch.where(dots < 0, -1.0, 1.0).to(q.dtype)
    first = torch.ones_like(flips.narrow(dim, 0, 1))
    signs = torch.cumprod(torch.cat((first, flips), dim=dim), dim=dim)
    return q * signs[..., None]


@_numpy_or_torch
def quat_mirror(q, axis: int):
    """The rotation seen in a mirror whose plane has the world ``axis`` (0, 1, 2) as normal."""
    _check_last(q, 4, "q")
    sign = -torch.ones(4, dtype=q.dtype)
    sign[0] = 1.0
    sign[axis + 1] = 1.0
    return q * sign


def _to_scipy(q):
    return np.concatenate((q[..., 1:], q[..., :1]), axis=-1)


def _from_scipy(q):
    return np.concatenate((q[..., 3:], q[..., :3]), axis=-1)


def _check_euler_order(order):
    if not (isinstance(order, str) and 1 <= len(order) <= 3 and (set(order) <= set("XYZ") or set(order) <= set("xyz"))):
        raise ValueError(
            f"Euler sequence {order!r} not understood: expected 1 to 3 axes, upper case 'XYZ' (intrinsic) "
            "or lower case 'xyz' (extrinsic), e.g. 'XYZ', 'ZXY', 'zyx'"
        )


def quat_from_euler(angles, order: str = "XYZ", degrees: bool = True):
    """Unit quaternions from Euler angles ``(..., len(order))`` in the stated sequence (any array-like).

    One to three axes, as in SciPy (BVH joints with fewer rotation channels use the shorter sequences).

    Examples
    --------
    >>> quat_from_euler(np.array([0.0, 0.0, 90.0]), "XYZ").round(4)
    array([0.7071, 0.    , 0.    , 0.7071])
    """
    if not isinstance(angles, torch.Tensor):
        angles = np.asarray(angles, dtype=np.float64)
    return _quat_from_euler(angles, order, degrees)


@_numpy_or_torch
def _quat_from_euler(angles, order, degrees):
    _check_euler_order(order)
    _check_last(angles, len(order), "angles")
    half = (torch.deg2rad(angles) if degrees else angles) / 2
    cos, sin = torch.cos(half).movedim(-1, 0), torch.sin(half).movedim(-1, 0)
    axes = ["XYZ".index(a) for a in order.upper()]
    q = [cos[0], torch.zeros_like(cos[0]), torch.zeros_like(cos[0]), torch.zeros_like(cos[0])]
    q[1 + axes[0]] = sin[0]
    sign = 1.0 if order.isupper() else -1.0  # intrinsic: q (c + s e_i); extrinsic: (c + s e_i) q
    for i, c, s in zip(axes[1:], cos[1:], sin[1:]):  # one-axis products, component-wise: 8 multiplies
        j, k = (i + 1) % 3, (i + 2) % 3
        w, qi, qj, qk = q[0], q[1 + i], q[1 + j], q[1 + k]
        q[0], q[1 + i] = w * c - qi * s, qi * c + w * s
        q[1 + j], q[1 + k] = qj * c + sign * qk * s, qk * c - sign * qj * s
    return torch.stack(q, dim=-1)


def quat_to_euler(q, order: str = "XYZ", degrees: bool = True):
    """Euler angles ``(..., len(order))`` in the stated sequence from quaternions ``(..., 4)`` (NumPy, via SciPy)."""
    _check_euler_order(order)
    q = np.asarray(q, dtype=np.float64)
    _check_last(q, 4, "q")
    rot = Rotation.from_quat(_to_scipy(q.reshape(-1, 4)))
    with warnings.catch_warnings():  # at gimbal lock SciPy picks one solution; its warning is noise here
        warnings.simplefilter("ignore", UserWarning)
        angles = rot.as_euler(order, degrees=degrees)
    return angles.reshape(q.shape[:-1] + (3,))
