"""Joints near filters strike them: which filters, when, how strongly, and with what signal."""

import numpy as np
import pytest

import workbench as wb
from workbench.core.instrument import ModalBank
from workbench.core.instrument.excitation import Exciter, ExciterConfig

FS, FPS = 48_000, 50.0
PER_FRAME = int(FS / FPS)


@pytest.fixture()
def filters():
    return ModalBank().positions()


def path_past(filters, index, frames=20, miss_cm=10.0):
    """One joint moving on a straight line that passes ``miss_cm`` from filter ``index`` halfway."""
    centre = filters[index]
    outward = np.array([centre[0], 0, centre[2]]) / np.hypot(centre[0], centre[2])
    along = np.cross(outward, [0, 1, 0])
    t = np.linspace(-60, 60, frames)
    return (centre + outward * miss_cm + t[:, None] * along)[:, None, :]


def test_a_scripted_path_strikes_exactly_the_filters_it_passes_near(filters):
    exciter = Exciter(filters, ExciterConfig(radius_cm=25.0), FS, FPS)
    path = path_past(filters, 54)
    out = exciter.render(path)
    near = np.linalg.norm(filters[:, None] - path[:, 0][None], axis=-1).min(1) < 25.0
    assert sorted({e.filter for e in exciter.events}) == np.flatnonzero(near).tolist()
    assert 54 in {e.filter for e in exciter.events} and len(exciter.events) == near.sum()
    assert set(np.flatnonzero(np.abs(out).sum(0)).tolist()) == set(np.flatnonzero(near).tolist())
    hit = next(e for e in exciter.events if e.filter == 54)
    assert out[hit.sample, 54] == pytest.approx(10000.0 * hit.strength) and 0 < hit.strength <= 1
    assert hit.sample % PER_FRAME == 0


def test_staying_near_strikes_once_and_leaving_and_returning_strikes_again(filters):
    exciter = Exciter(filters, ExciterConfig(radius_cm=10.0), FS, FPS)
    at, away = filters[7][None], filters[7][None] + [0, 0, 200]
    exciter.render(np.stack([at, at, at, away, away, at]))
    assert [e.filter for e in exciter.events] == [7, 7]
    assert [e.sample // PER_FRAME for e in exciter.events] == [0, 5]


def test_impulse_chains_span_blocks(filters):
    exciter = Exciter(filters, ExciterConfig(kind="chain", chain_rate=10.0, chain_count=4, radius_cm=10.0), FS, FPS)
    at = filters[12][None]
    blocks = [exciter.render(np.stack([at] * 5)) for _ in range(4)]  # 0.1 s each; impulses every 0.1 s
    hits = np.concatenate(blocks)[:, 12].nonzero()[0]
    assert hits.tolist() == [0, 4800, 9600, 14400]


def test_pink_noise_follows_the_envelope(filters):
    exciter = Exciter(filters, ExciterConfig(kind="noise", attack=0.01, release=0.05, radius_cm=10.0), FS, FPS)
    at, away = filters[3][None], filters[3][None] + [0, 0, 200]
    out = exciter.render(np.stack([at] * 10 + [away] * 15))[:, 3]
    loud = np.sqrt((out[PER_FRAME * 3 : PER_FRAME * 10] ** 2).mean())
    later = np.sqrt((out[PER_FRAME * 20 :] ** 2).mean())
    assert loud > 0.1 and later < 0.01 * loud
    spectrum = np.abs(np.fft.rfft(out[: PER_FRAME * 10])) ** 2
    freqs = np.fft.rfftfreq(PER_FRAME * 10, 1 / FS)
    low, high = spectrum[(freqs > 100) & (freqs < 1000)].mean(), spectrum[(freqs > 5000) & (freqs < 10000)].mean()
    assert low > 3 * high, "pink: more energy low than high"


def test_unknown_kind_is_named_by_the_one_check_and_the_instrument_keeps_its_kind(dance_a):
    message = "excitation kind must be one of impulse, chain, noise, got 'laser'"
    with pytest.raises(wb.WorkbenchError, match=message):
        ExciterConfig(kind="laser")
    instrument = wb.Instrument(dance_a.skeleton)
    with pytest.raises(wb.WorkbenchError, match=message):
        instrument.set_kind("laser")
    assert instrument.exciter.config.kind == "impulse"


def test_no_exciting_joint_is_silence_not_a_failure(dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    instrument.render(np.zeros((2, len(dance_a.skeleton.names), 3)))
    instrument.set_joints(())
    audio = instrument.render(np.zeros((4, len(dance_a.skeleton.names), 3)))
    assert audio.shape == (4 * 960, 2) and np.isfinite(audio).all()
    assert instrument.exciter.strengths(np.zeros((0, 3))).shape == (instrument.bank.n_filters,)


def test_strike_events_carry_the_joint_that_struck(dance_a):
    instrument = wb.Instrument(dance_a.skeleton)
    positions = dance_a.positions()
    filters = instrument.bank.positions()
    per_frame = 960
    for f in range(len(positions)):
        instrument.render(positions[f : f + 1])
    events = list(instrument.exciter.events)
    assert events and {e.joint for e in events} <= set(instrument.exciter.config.joints)
    for e in events:
        frame = e.sample // per_frame
        points = positions[frame, instrument.points]
        nearest = instrument.exciter.config.joints[int(np.argmin(np.linalg.norm(points - filters[e.filter], axis=1)))]
        assert e.joint == nearest


def test_the_fused_noise_kernel_is_the_pink_filter_times_the_envelope():
    """`_add_noise` against scipy's lfilter of the same white noise, over two blocks (the state carried)
    and with the envelope held at 1 (the strength is what it already was)."""
    from scipy.signal import lfilter

    from workbench.core.instrument.excitation import _PINK_A, _PINK_B, _add_noise

    rng = np.random.default_rng(3)
    columns, per_frame, frames = np.array([1, 4]), 960, 2
    out = np.zeros((frames * per_frame, 6))
    state, envelope = np.zeros((3, 2)), np.ones(2)
    steps = np.arange(1, per_frame + 1)
    rise, fall = np.exp(-steps / 480.0), np.exp(-steps / 2400.0)
    whites = [rng.standard_normal((frames * per_frame, 2)).astype(np.float32) for _ in range(2)]
    zi = np.zeros((3, 2))
    for white in whites:
        block = np.zeros_like(out)
        _add_noise(block, columns, white, state, np.ones((frames, 2)), envelope, rise, fall, 0.5)
        pink, zi = lfilter(_PINK_B, _PINK_A, white, axis=0, zi=zi)
        np.testing.assert_allclose(block[:, columns], 0.5 * pink, atol=1e-12)
        assert not block[:, [0, 2, 3, 5]].any()
    np.testing.assert_allclose(state, zi, atol=1e-12)
