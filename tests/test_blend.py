import numpy as np
import pytest

import workbench as wb
from workbench.core.quat import quat_angle


def windows(rotations, length, hop):
    starts = range(0, len(rotations) - length + 1, hop)
    return np.stack([rotations[s : s + length] for s in starts])


@pytest.mark.parametrize("hop", [1, 2, 4, 8])
def test_consecutive_windows_of_a_motion_come_out_unchanged(dance_a, hop):
    rot = dance_a.rotations[: 8 + hop * ((dance_a.n_frames - 8) // hop)]
    out = wb.blend_sequences(windows(rot, 8, hop), hop=hop)
    assert out.shape == rot.shape
    assert np.degrees(quat_angle(out, rot)).max() < 1e-5


def test_identical_sequences_with_sign_flips_come_out_unchanged(dance_a):
    seq = dance_a.rotations[:8]
    flipped = [seq * (-1 if k % 2 else 1) for k in range(6)]
    out = wb.blend_sequences(np.stack([np.roll(seq, 0, 0)] * 6), hop=4)
    out_flipped = wb.blend_sequences(np.stack(flipped), hop=4)
    assert np.allclose(out_flipped, out)
    assert ((out_flipped[1:] * out_flipped[:-1]).sum(-1) >= 0).all(), "the stream stays sign-continuous"


def test_blend_between_different_sequences_is_continuous(dance_a):
    """Two unrelated sequences: the seam is spread over the overlap instead of jumping."""
    a, b = dance_a.rotations[:8], dance_a.rotations[40:48]
    seqs = np.stack([a, a, b, b])
    out = wb.blend_sequences(seqs, hop=4)
    steps = np.degrees(quat_angle(out[1:], out[:-1])).max(axis=1)
    hard_cut = np.degrees(quat_angle(a[-1], b[0])).max()
    assert steps.max() < 0.6 * hard_cut
    assert np.degrees(quat_angle(out[:4], a[:4])).max() < 1e-6  # before the overlap: a alone
    assert np.degrees(quat_angle(out[-4:], b[-4:])).max() < 1e-6  # after it: b alone


def test_streaming_equals_offline(dance_a):
    seqs = windows(dance_a.rotations[::-1].copy(), 8, 3)
    blender = wb.StreamBlender(8, 4)
    streamed = np.concatenate([blender.push(s) for s in seqs] + [blender.flush()])
    assert np.allclose(streamed, wb.blend_sequences(seqs, hop=4))
    assert blender.push(seqs[0]).shape == (4, 13, 4)  # flushed: a new stream starts


def test_window_is_positive_and_partition_of_unity_at_half_hop():
    w = wb.hann_window(8)
    assert (w > 0).all() and np.allclose(w[:4] + w[4:], 1) and np.allclose(w, w[::-1])


def test_bad_sequences_are_refused_without_losing_the_stream(dance_a):
    blender = wb.StreamBlender(8, 4)
    blender.push(dance_a.rotations[:8])
    with pytest.raises(ValueError, match=r"sequence must be \(8, J, 4\)"):
        blender.push(dance_a.rotations[:7])
    with pytest.raises(ValueError, match="12 joints, the stream has 13"):
        blender.push(dance_a.rotations[:8, :12])
    assert blender.push(dance_a.rotations[4:12]).shape == (4, 13, 4)
    with pytest.raises(ValueError, match="hop"):
        wb.StreamBlender(8, 9)


def twitch(frames: int, hop: int = 4, degrees: float = 5.0) -> np.ndarray:
    """One joint turning ``degrees`` each way about x, once a hop: the wobble of disagreeing windows."""
    angle = np.radians(degrees) * np.sin(2 * np.pi * np.arange(frames) / hop)
    return np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * angle, 0 * angle], -1)[:, None]


@pytest.mark.parametrize("hop", [2, 3, 4, 8])
def test_the_notch_takes_the_hop_frequency_out(hop):
    still = wb.HopNotch(hop)(twitch(200, hop))
    assert np.degrees(quat_angle(still[-50:], np.array([1.0, 0, 0, 0]))).max() < 0.05


def test_the_notch_leaves_the_dance_as_it_is(dance_b):
    """The recording itself (a dance, nearly all below 6 Hz) comes through within a degree, and a held pose
    exactly: the filter changes nothing at rest."""
    rot = dance_b.rotations
    through = wb.HopNotch(4)(rot)
    assert np.degrees(quat_angle(through, rot)).mean() < 1.0
    held = np.repeat(rot[:1], 30, 0)
    assert np.degrees(quat_angle(wb.HopNotch(4)(held), held)).max() < 1e-6


def test_the_notch_streams_in_hops_as_it_filters_the_whole_and_ignores_signs(dance_a):
    rot = dance_a.rotations[:80]
    whole = wb.HopNotch(4)(rot)
    notch = wb.HopNotch(4)
    flips = np.where(np.arange(80) % 3 == 0, -1.0, 1.0)[:, None, None]  # q and -q are one rotation
    hops = np.concatenate([notch(chunk) for chunk in np.split(rot * flips, 20)])
    assert np.degrees(quat_angle(hops, whole)).max() < 1e-9
    notch.reset()
    assert np.degrees(quat_angle(notch(rot[:4]), whole[:4])).max() < 1e-9  # reset: a new stream


def test_without_a_wobble_frequency_or_a_pole_the_notch_passes_and_a_bad_pole_is_refused(dance_a):
    rot = dance_a.rotations[:20]
    assert np.array_equal(wb.HopNotch(1)(rot), rot) and np.array_equal(wb.HopNotch(4, None)(rot), rot)
    with pytest.raises(ValueError, match="pole"):
        wb.HopNotch(4, 1.0)


@pytest.mark.slow
def test_the_engine_plays_through_the_notch(dance_a):
    model = wb.load_model()
    plain, notched = (wb.Engine(model, dance_a, notch=n) for n in (None, wb.Engine.NOTCH))
    blend = plain.render(40).rotations
    assert np.degrees(quat_angle(notched.render(40).rotations, wb.HopNotch(4)(blend))).max() < 1e-9
