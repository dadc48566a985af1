import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from workbench.core import quat as Q

rng = np.random.default_rng(0)


def random_quats(n):
    return Rotation.random(n, random_state=1).as_quat(scalar_first=True)


def test_mul_and_rotate_match_scipy():
    a, b = random_quats(200), random_quats(200)[::-1].copy()
    v = rng.normal(size=(200, 3))
    ref = Rotation.from_quat(a, scalar_first=True) * Rotation.from_quat(b, scalar_first=True)
    assert np.degrees(Q.quat_angle(Q.quat_mul(a, b), ref.as_quat(scalar_first=True))).max() < 1e-6
    assert np.allclose(Q.quat_rotate(a, v), Rotation.from_quat(a, scalar_first=True).apply(v))
    assert np.allclose(Q.quat_mul(a, Q.quat_conj(a)), [1, 0, 0, 0])


def test_torch_in_torch_out_with_gradients():
    a = torch.tensor(random_quats(5), requires_grad=True)
    out = Q.quat_rotate(a, torch.ones(3, dtype=torch.float64))
    assert isinstance(out, torch.Tensor) and out.shape == (5, 3)
    out.sum().backward()
    assert a.grad is not None and torch.isfinite(a.grad).all()


@pytest.mark.parametrize("order", ["XYZ", "ZXY", "ZYX", "YXZ", "xyz", "zyx", "XYX", "Z", "ZX"])
def test_euler_both_ways_match_scipy(order):
    angles = rng.uniform(-180, 180, size=(300, len(order)))
    ref = Rotation.from_euler(order, angles, degrees=True).as_quat(scalar_first=True)
    assert np.degrees(Q.quat_angle(Q.quat_from_euler(angles, order), ref)).max() < 1e-6
    if len(order) == 3:
        back = Q.quat_from_euler(Q.quat_to_euler(ref, order), order)
        assert np.degrees(Q.quat_angle(back, ref)).max() < 1e-6


@pytest.mark.parametrize("order", ["XQZ", "", "XYZW", "Xyz", 3])
def test_euler_sequence_not_understood(order):
    with pytest.raises(ValueError, match="Euler sequence"):
        Q.quat_from_euler(np.zeros(3), order)


def test_slerp_endpoints_midpoint_and_short_path():
    a, b = random_quats(50), random_quats(50)[::-1].copy()
    assert np.allclose(Q.quat_angle(Q.quat_slerp_shortest(a, b, 0.0), a), 0, atol=1e-6)
    assert np.allclose(Q.quat_angle(Q.quat_slerp_shortest(a, b, 1.0), b), 0, atol=1e-6)
    mid = Q.quat_slerp_shortest(a, -b, 0.5)  # -b is the same rotation: the path must not go the long way
    half = Q.quat_angle(a, b) / 2
    assert np.allclose(Q.quat_angle(a, mid), half, atol=1e-6)
    assert np.allclose(Q.quat_slerp_shortest(a, a, 0.3), a)


def test_power_is_the_slerp_from_the_identity_the_short_way():
    q, identity = random_quats(50), np.tile([1.0, 0, 0, 0], (50, 1))
    for t in (0.0, 0.3, 0.8, 1.0):
        assert np.allclose(Q.quat_power(q, t), Q.quat_slerp_shortest(identity, q, t), atol=1e-12)
        assert np.allclose(Q.quat_power(-q, t), Q.quat_slerp_shortest(identity, q, t), atol=1e-12)
    assert np.array_equal(Q.quat_power(identity, 0.8), identity)


def test_make_continuous_removes_sign_flips_only():
    q = random_quats(1)[0] * np.ones((20, 1))
    q = q + rng.normal(scale=0.01, size=q.shape)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    flipped = q * np.where(rng.random(20) < 0.5, -1, 1)[:, None]
    out = Q.quat_make_continuous(flipped)
    assert ((out[1:] * out[:-1]).sum(-1) >= 0).all()
    assert np.allclose(np.abs(out), np.abs(flipped))


def test_bad_shapes_raise_value_error_with_shape():
    with pytest.raises(ValueError, match=r"\(5, 3\)"):
        Q.quat_mul(np.zeros((5, 3)), np.zeros((5, 4)))


def test_numpy_and_torch_compute_the_same_maths():
    """The functions are written once (the array API): NumPy at play time, torch in training, one answer."""
    from workbench.core.fk import forward_kinematics

    a, b = random_quats(50), random_quats(50)[::-1].copy()
    v, t = rng.normal(size=(50, 3)), rng.random(50)
    cases = [
        (Q.quat_mul, (a, b)),
        (Q.quat_rotate, (a, v)),
        (Q.quat_conj, (a,)),
        (Q.quat_angle, (a, b)),
        (Q.quat_slerp_shortest, (a, b, t)),
        (lambda q: Q.quat_power(q, 0.3), (a,)),
        (Q.quat_make_continuous, (a * np.sign(rng.normal(size=(50, 1))),)),
        (lambda q: Q.quat_mirror(q, 0), (a,)),
        (Q.quat_from_axis_angle, (v / np.linalg.norm(v, axis=1, keepdims=True), t)),
        (lambda e: Q.quat_from_euler(e, "ZXY"), (v * 50,)),
    ]
    for fn, args in cases:
        ours = fn(*args)
        theirs = fn(*(torch.from_numpy(x) for x in args))
        assert isinstance(ours, np.ndarray) and isinstance(theirs, torch.Tensor)
        assert np.allclose(ours, theirs.numpy(), atol=1e-12), fn
    rot = random_quats(24).reshape(2, 12, 4)
    offsets, parents = rng.normal(size=(14, 3)), [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 3, 6, 10]
    angles = torch.from_numpy(rot).requires_grad_()
    positions = forward_kinematics(angles, offsets, parents)
    assert np.allclose(positions.detach().numpy(), forward_kinematics(rot, offsets, parents), atol=1e-12)
    positions.sum().backward()
    assert angles.grad is not None and torch.isfinite(angles.grad).all() and angles.grad.abs().sum() > 0
