"""The modal bank: resonators that ring where and as long as they should, coupling, limiting."""

import numpy as np
import pytest

from workbench.core.instrument import BankConfig, ModalBank, default_tuning, reference_render

FS = 48_000


def impulse(bank, index, n, amplitude=1.0):
    x = np.zeros((n, bank.n_filters))
    x[0, index] = amplitude
    return x


def test_an_isolated_filter_rings_at_its_frequency_and_decays_in_its_t60():
    freq = np.array([[440.0, 1000.0, 2000.0]])
    bank = ModalBank(
        BankConfig(rings=1, per_ring=3, frequencies=freq, t60=0.5, coupling_horizontal=0.0, coupling_vertical=0.0, master=1.0)
    )
    out = bank.render(impulse(bank, 0, FS, amplitude=1e-3))[:, 0]  # small: the output limiter stays linear
    spectrum = np.abs(np.fft.rfft(out))
    peak = np.fft.rfftfreq(len(out), 1 / FS)[spectrum.argmax()]
    assert peak == pytest.approx(440.0, rel=0.01)
    frame = FS // 50
    rms = np.sqrt((out[: len(out) // frame * frame].reshape(-1, frame) ** 2).mean(1))
    db = 20 * np.log10(rms / rms[1])
    t = (np.arange(len(db)) + 0.5) * frame / FS
    slope = np.polyfit(t[1:30], db[1:30], 1)[0]  # dB per second
    assert -60 / slope == pytest.approx(0.5, rel=0.03)


def test_without_coupling_no_energy_crosses_filters():
    bank = ModalBank(BankConfig(coupling_horizontal=0.0, coupling_vertical=0.0))
    bank.render(impulse(bank, 37, 4800))
    moved = np.flatnonzero(np.abs(bank.state).sum(0))
    assert moved.tolist() == [37]


def test_with_coupling_energy_reaches_the_neighbours_and_only_them_first():
    bank = ModalBank(BankConfig(coupling_horizontal=0.05, coupling_vertical=0.05))
    per_ring = bank.config.per_ring
    bank.render(impulse(bank, 3 * per_ring, 2))  # ring 3, the first filter: its left neighbour wraps around
    reached = set(np.flatnonzero(np.abs(bank.state).sum(0)).tolist())
    assert reached == {30, 31, 39, 20, 40}
    bank.render(np.zeros((2, bank.n_filters)))
    assert len(set(np.flatnonzero(np.abs(bank.state).sum(0)).tolist())) > 5


def test_the_limiters_bound_everything_under_maximal_feedback():
    config = BankConfig(coupling_horizontal=1.0, coupling_vertical=1.0, gain=20.0, t60=60.0, drive=0.5, master=20.0)
    bank = ModalBank(config)
    rng = np.random.default_rng(0)
    peak = 0.0
    for block in range(100):  # 10 s in blocks of 0.1 s, with bursts of loud noise
        x = rng.normal(size=(4800, bank.n_filters)) * (50.0 if block % 10 == 0 else 0.0)
        out = bank.render(x)
        assert np.isfinite(out).all() and np.isfinite(bank.state).all()
        peak = max(peak, np.abs(out).max())
    assert peak <= 1.0 and peak > 0.5, peak


@pytest.mark.parametrize("rings, per_ring", [(10, 10), (4, 7), (1, 3)])
def test_the_compiled_kernel_matches_the_numpy_reference(rings, per_ring):
    """On the default cylinder, on one with more filters around than rings (rows and columns cannot be
    mixed up unnoticed) and on a single smallest ring (no filter above or below)."""
    bank = ModalBank(BankConfig(rings=rings, per_ring=per_ring, coupling_horizontal=0.1, coupling_vertical=0.05, drive=2.0))
    x = np.random.default_rng(1).normal(size=(3000, bank.n_filters)) * 0.3
    bank.render(x[:1000])  # some state to start from
    expected = reference_render(bank, x[1000:])
    assert np.abs(bank.render(x[1000:]) - expected).max() < 1e-9


def test_a_field_changed_in_place_is_heard_from_the_next_block():
    """The filters' coefficients are worked out once per setting: a field set on the config itself, or
    a frequency changed inside its array, must still reach the next block."""
    config = BankConfig(frequencies=default_tuning(10, 10))
    bank = ModalBank(config)
    x = np.random.default_rng(2).normal(size=(2000, bank.n_filters)) * 0.3
    bank.render(x[:500])
    for change in (
        lambda: setattr(config, "t60", 0.2),
        lambda: setattr(config, "gain", 2.5),
        lambda: config.frequencies.__setitem__((3, 4), 2000.0),
    ):
        change()
        expected = reference_render(bank, x[500:1000])
        assert np.abs(bank.render(x[500:1000]) - expected).max() < 1e-9


def test_silence_decays_to_exact_zeros_and_bad_samples_are_ignored():
    bank = ModalBank(BankConfig(t60=0.05))
    bank.render(impulse(bank, 5, 100))
    for _ in range(20):
        bank.render(np.zeros((4800, bank.n_filters)))
    assert not bank.state.any(), "tiny state is flushed, no denormals linger"
    x = np.full((100, bank.n_filters), np.nan)
    assert np.isfinite(bank.render(x)).all()
    with pytest.raises(ValueError, match=r"excitation must be \(samples, 100\)"):
        bank.render(np.zeros((10, 7)))


def test_geometry_and_panning():
    bank = ModalBank()
    pos = bank.positions()
    assert pos.shape == (100, 3)
    assert np.allclose(np.hypot(pos[:, 0], pos[:, 2]), 50.0)
    assert pos[:, 1].min() == -80.0 and pos[:, 1].max() == 75.0
    pan = bank.pan()
    right = pos[:, 2] > 1
    assert (pan[right, 1] > pan[right, 0]).all() and (pan[pos[:, 2] < -1, 0] > pan[pos[:, 2] < -1, 1]).all()
