"""Quaternion maths as batch-first pure functions, written once for NumPy and for torch.

Conventions, stated once: quaternions are ``(..., 4)`` arrays ordered (w, x, y, z), real part first;
the product is Hamilton's; rotations act on column vectors, ``quat_rotate(q, v) = q v q*``. The
functions are written against the Python array API standard (through ``array-api-compat``): given
NumPy arrays they compute in NumPy (playing needs no torch), given torch tensors in torch with
gradients (the model's losses), and return the kind they were given. Euler angles follow
``scipy.spatial.transform.Rotation``: an upper-case sequence such as ``'XYZ'`` is intrinsic, a
lower-case one extrinsic.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from array_api_compat import array_namespace, device, is_array_api_obj
from scipy.spatial.transform import Rotation

from .errors import ArrayError

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_rotate",
    "quat_from_axis_angle",
    "quat_slerp_shortest",
    "quat_power",
    "quat_angle",
    "quat_between",
    "quat_make_continuous",
    "quat_mirror",
    "quat_from_euler",
    "quat_to_euler",
]


def namespace(*arrays):
    """The array namespace of the arrays among ``arrays`` (NumPy for plain Python values)."""
    found = [a for a in arrays if is_array_api_obj(a)]
    return array_namespace(*found) if found else array_namespace(np.empty(0))


def _check_last(x, size, name):
    if x.shape[-1:] != (size,):
        raise ArrayError(f"{name} must have shape (..., {size}), got {tuple(x.shape)}")


def _constant(xp, values, like):
    """``values`` as an array of ``like``'s dtype on its device."""
    return xp.asarray(values, dtype=like.dtype, device=device(like))


def quat_mul(a, b):
    """Hamilton product ``a b``, shapes ``(..., 4)`` broadcast."""
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    xp = namespace(a, b)
    return xp.stack(hamilton(xp.unstack(a, axis=-1), xp.unstack(b, axis=-1)), axis=-1)


def hamilton(a, b):
    """The Hamilton product of quaternions given as their components ``(w, x, y, z)``, each an array:
    the one formula behind `quat_mul` and forward kinematics, which keeps each component in an array of
    its own (`workbench.core.fk`)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conj(q):
    """Conjugate (the inverse of a unit quaternion), ``(..., 4)``."""
    _check_last(q, 4, "q")
    return q * _constant(namespace(q), [1.0, -1.0, -1.0, -1.0], q)


def quat_rotate(q, v):
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    _check_last(q, 4, "q")
    _check_last(v, 3, "v")
    xp = namespace(q, v)
    return xp.stack(rotated(xp.unstack(q, axis=-1), xp.unstack(v, axis=-1)), axis=-1)


def rotated(q, v):
    """Vectors given as their components ``(x, y, z)`` rotated by unit quaternions given as theirs
    ``(w, x, y, z)``: v + 2w (u × v) + 2u × (u × v), the cross products written out (torch.linalg.cross's
    backward is several times slower)."""
    w, x, y, z = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


def quat_from_axis_angle(axis, angle):
    """Unit quaternion of a rotation by ``angle (...)`` radians about unit ``axis (..., 3)``."""
    _check_last(axis, 3, "axis")
    xp = namespace(axis)
    half = xp.asarray(angle, dtype=axis.dtype, device=device(axis))[..., None] / 2
    shape = tuple(np.broadcast_shapes(tuple(half.shape[:-1]), tuple(axis.shape[:-1])))
    return xp.concat((xp.broadcast_to(xp.cos(half), shape + (1,)), xp.sin(half) * xp.broadcast_to(axis, shape + (3,))), axis=-1)


def quat_power(q, t: float):
    """``q`` to the power ``t``: the rotation about the same axis by ``t`` times the angle, taken the short
    way; the same as `quat_slerp_shortest` from the identity to ``q``, with less work. ``q (..., 4)`` unit."""
    _check_last(q, 4, "q")
    xp = namespace(q)
    q = xp.where(q[..., :1] < 0, -q, q)
    sin_half = xp.linalg.vector_norm(q[..., 1:], axis=-1, keepdims=True)
    half = xp.atan2(sin_half, q[..., :1])
    scale = xp.where(
        sin_half > 1e-12, xp.sin(t * half) / xp.where(sin_half > 1e-12, sin_half, xp.ones_like(sin_half)), _constant(xp, t, q)
    )
    return xp.concat((xp.cos(t * half), scale * q[..., 1:]), axis=-1)


def quat_slerp_shortest(a, b, t):
    """Spherical interpolation from ``a`` to ``b`` at ``t`` in [0, 1], always along the short arc.

    ``a, b (..., 4)`` unit; ``t`` a float or an array broadcastable to ``(...)``.
    """
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    xp = namespace(a, b)
    t = xp.asarray(t, dtype=a.dtype, device=device(a))[..., None]
    dot = xp.sum(a * b, axis=-1, keepdims=True)
    b = xp.where(dot < 0, -b, b)
    theta = xp.acos(xp.clip(xp.abs(dot), max=1.0))
    sin_theta = xp.sin(theta)
    close = sin_theta < 1e-6
    safe = xp.where(close, xp.ones_like(sin_theta), sin_theta)
    wa = xp.where(close, 1 - t, xp.sin((1 - t) * theta) / safe)
    wb = xp.where(close, t, xp.sin(t * theta) / safe)
    out = wa * a + wb * b
    return out / xp.linalg.vector_norm(out, axis=-1, keepdims=True)


def quat_between(a, b):
    """The shortest rotation (w, x, y, z) that turns the direction ``a`` onto the direction ``b`` (NumPy,
    one pair of 3-vectors); half a turn about an axis across ``a`` where they are opposite."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    w = 1.0 + float(a @ b)
    if w < 1e-8:
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return np.array([0.0, *(axis / np.linalg.norm(axis))])
    q = np.array([w, *np.cross(a, b)])  # (1 + a·b, a × b), normalised
    return q / np.linalg.norm(q)


def quat_angle(a, b):
    """Angle in radians of the rotation between ``a`` and ``b`` (q and -q are the same rotation)."""
    _check_last(a, 4, "a")
    _check_last(b, 4, "b")
    xp = namespace(a, b)
    d = quat_mul(quat_conj(a), b)  # atan2 stays accurate for tiny angles, where acos of a dot does not
    return 2 * xp.atan2(xp.linalg.vector_norm(d[..., 1:], axis=-1), xp.abs(d[..., 0]))


def quat_make_continuous(q, dim: int = 0):
    """Flip signs along ``dim`` (time) so that consecutive quaternions have a non-negative dot product."""
    _check_last(q, 4, "q")
    xp = namespace(q)
    dim = dim % (q.ndim - 1)
    if q.shape[dim] < 2:
        return q * 1
    before = (slice(None),) * dim
    dots = xp.sum(q[before + (slice(1, None),)] * q[before + (slice(None, -1),)], axis=-1)
    flips = xp.where(dots < 0, _constant(xp, -1.0, q), _constant(xp, 1.0, q))
    first = xp.ones_like(flips[before + (slice(0, 1),)])
    signs = xp.cumulative_prod(xp.concat((first, flips), axis=dim), axis=dim)
    return q * signs[..., None]


def quat_mirror(q, axis: int):
    """The rotation seen in a mirror whose plane has the world ``axis`` (0, 1, 2) as normal."""
    _check_last(q, 4, "q")
    sign = [1.0, -1.0, -1.0, -1.0]
    sign[axis + 1] = 1.0
    return q * _constant(namespace(q), sign, q)


def _to_scipy(q):
    return np.concatenate((q[..., 1:], q[..., :1]), axis=-1)


def _check_euler_order(order):
    if not (isinstance(order, str) and 1 <= len(order) <= 3 and (set(order) <= set("XYZ") or set(order) <= set("xyz"))):
        raise ArrayError(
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
    _check_euler_order(order)
    if not is_array_api_obj(angles):
        angles = np.asarray(angles, dtype=np.float64)
    _check_last(angles, len(order), "angles")
    xp = namespace(angles)
    half = (angles * (math.pi / 180) if degrees else angles) / 2
    cos, sin = xp.cos(half), xp.sin(half)
    axes = ["XYZ".index(a) for a in order.upper()]
    zero = xp.zeros_like(cos[..., 0])
    q = [cos[..., 0], zero, zero, zero]
    q[1 + axes[0]] = sin[..., 0]
    sign = 1.0 if order.isupper() else -1.0  # intrinsic: q (c + s e_i); extrinsic: (c + s e_i) q
    for n, i in enumerate(axes[1:], start=1):  # one-axis products, component-wise: 8 multiplies
        c, s = cos[..., n], sin[..., n]
        j, k = (i + 1) % 3, (i + 2) % 3
        w, qi, qj, qk = q[0], q[1 + i], q[1 + j], q[1 + k]
        q[0], q[1 + i] = w * c - qi * s, qi * c + w * s
        q[1 + j], q[1 + k] = qj * c + sign * qk * s, qk * c - sign * qj * s
    return xp.stack(q, axis=-1)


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
