"""The digital instrument's modal bank (docs/design.md §6): coupled resonators on a cylinder around the dancer.

``rings × per_ring`` two-pole resonators sit on a cylinder centred on the dancer's vertical axis. Each
filter i is ``y[n] = b0·u[n] + 2R·cos(ω)·y[n−1] − R²·y[n−2]`` with pole radius R = 0.001^(1/(T60·fs))
(a 60 dB decay in T60 seconds) and b0 = gain·(1 − R)·2·sin(ω), which makes the peak gain at resonance
about ``gain``; that keeps the coupled network's loop gain small, so it rings down instead of
self-oscillating at the default coupling. (A unit impulse then rings with an amplitude of only 2(1 − R),
which is why the exciter scales its strikes by ``strike_gain``.) Its input is the external excitation plus what its four neighbours (around the ring,
closed into a loop, and the rings above and below) send it through a limiter:
``u_i[n] = x_i[n] + Σ_j k·clip(drive·y_j[n−1])/drive``, so feedback stays bounded whatever the settings.
The filters are mixed to stereo by their angle around the dancer and the mix goes through a final
limiter, so the output never exceeds ±1. ``clip`` is `soft_clip`, a tanh-like curve that is exactly ±1
beyond ±3 (twice as fast as tanh here). State below 1e-30 is flushed after each block (denormals
would make the kernel many times slower).

Defaults derived from the bundled clips (hands and feet, relative to the root, all 20 clips): their
horizontal distance from the vertical axis is 35 cm at the median, 49 cm at the 75th percentile and
67 cm at the 90th, so the radius is 50 cm; their height runs from −83 cm (1st percentile) to +76 cm
(99th), so the rings span −80 … +75 cm.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

import numba
import numpy as np
from scipy.io import wavfile

from ..errors import ArrayError, ControlError, SkeletonError
from ..motion.roles import body_height
from ..problems import Callbacks, Problems
from .excitation import Exciter, ExciterConfig

__all__ = [
    "BankConfig",
    "Instrument",
    "ModalBank",
    "PARAMETERS",
    "Parameter",
    "default_tuning",
    "pcm16",
    "play",
    "reference_render",
    "save_wav",
]


#: the instrument's playable parameters (MIDI, widgets, OSC): (config, field, low, high, curve);
#: "exp" for those heard in ratios
@dataclass(frozen=True)
class Parameter:
    """One playable parameter of the instrument, stated once: the config that holds it (``owner``: the
    bank's or the exciter's, a field of the same name), its range and how a fader maps onto it (``exp``
    where it is heard in ratios), the MIDI CC it has until another is learned, and its words on the page
    (a plain label with the unit in brackets, a one-sentence tooltip). The panel's sliders, MIDI's
    default faders, the OSC addresses and their documentation are all made from `PARAMETERS`."""

    name: str
    owner: str
    low: float
    high: float
    curve: str
    cc: int
    label: str
    tooltip: str


PARAMETERS = {
    p.name: p
    for p in (
        Parameter(
            "coupling_horizontal",
            "bank",
            0.0,
            0.2,
            "linear",
            cc=1,
            label="coupling around ↔",
            tooltip="How much each filter feeds its neighbours around its ring (0 … 0.2): more rings on and spreads.",
        ),
        Parameter(
            "coupling_vertical",
            "bank",
            0.0,
            0.2,
            "linear",
            cc=2,
            label="coupling up/down ↕",
            tooltip="How much each filter feeds the filters above and below it (0 … 0.2).",
        ),
        Parameter(
            "drive",
            "bank",
            0.5,
            20.0,
            "exp",
            cc=3,
            label="limiter drive",
            tooltip="How hard the limiters between the filters are driven (0.5 … 20): more drive keeps more energy circulating, rougher.",
        ),
        Parameter(
            "t60",
            "bank",
            0.05,
            5.0,
            "exp",
            cc=4,
            label="ring time (s)",
            tooltip="How long a struck filter rings, in seconds until it has faded by 60 dB (the T60).",
        ),
        Parameter(
            "gain",
            "bank",
            0.0,
            4.0,
            "linear",
            cc=5,
            label="filter gain (×)",
            tooltip="How loudly each filter answers a strike, as a factor (0 … 4).",
        ),
        Parameter(
            "master",
            "bank",
            0.0,
            2.0,
            "linear",
            cc=6,
            label="volume (×)",
            tooltip="The overall volume, as a factor (0 … 2); the output never exceeds full scale.",
        ),
        Parameter(
            "radius_cm",
            "exciter",
            5.0,
            60.0,
            "linear",
            cc=7,
            label="joint reach (cm)",
            tooltip="How close a joint must come to a filter to strike it, in cm.",
        ),
        Parameter(
            "attack",
            "exciter",
            0.001,
            1.0,
            "exp",
            cc=8,
            label="noise swell (s)",
            tooltip="Noise excitation: how fast it swells while a joint stays near a filter, in seconds.",
        ),
        Parameter(
            "release",
            "exciter",
            0.01,
            3.0,
            "exp",
            cc=9,
            label="noise fade (s)",
            tooltip="Noise excitation: how long it takes to fade after the joint leaves, in seconds.",
        ),
        Parameter(
            "chain_rate",
            "exciter",
            1.0,
            50.0,
            "exp",
            cc=10,
            label="chain rate (Hz)",
            tooltip="Chain excitation: impulses per second in each chain of strikes.",
        ),
    )
}


def default_tuning(rings: int, per_ring: int) -> np.ndarray:
    """Frequencies (Hz) ``(rings, per_ring)``: a pentatonic scale rising around each ring and an octave
    up every two rings, from A2 (110 Hz) at the lowest ring, capped at 5 kHz."""
    steps = np.array([0, 2, 4, 7, 9])
    k = np.arange(per_ring)
    semis = 12 * (k // len(steps)) + steps[k % len(steps)]
    ring_base = 6.0 * np.arange(rings)[:, None]  # a tritone per ring: every second ring an octave
    return np.minimum(110.0 * 2 ** ((ring_base + semis[None, :]) / 12), 5000.0)


#: `roles.body_height` of the dancer the cylinder's defaults were chosen for (the DeepMimic humanoid)
REFERENCE_HEIGHT_CM = 146.6


@dataclass
class BankConfig:
    """The instrument's geometry and physics; every field may be changed between blocks."""

    rings: int = 10
    per_ring: int = 10
    radius_cm: float = 50.0
    bottom_cm: float = -80.0
    top_cm: float = 75.0
    sample_rate: int = 48_000
    frequencies: np.ndarray | None = None  # (rings, per_ring) Hz; None: default_tuning
    t60: float = 1.5  # seconds, for every filter unless t60s is given
    t60s: np.ndarray | None = None
    gain: float = 1.0
    coupling_horizontal: float = 0.02
    coupling_vertical: float = 0.02
    drive: float = 4.0  # limiter drive in the coupling paths: larger limits earlier
    master: float = 0.5

    def __post_init__(self):
        if self.rings < 1 or self.per_ring < 3:
            raise ControlError(f"rings must be at least 1 and per_ring at least 3, got {self.rings!r} x {self.per_ring!r}")

    @classmethod
    def for_height(cls, height_cm: float) -> "BankConfig":
        """The default bank with its cylinder (radius, ring heights) scaled to a dancer of this
        `roles.body_height`, so that a small or a tall dancer reaches the filters as the reference one
        does; the scale is rounded to 0.1 %, so the reference dancer gets the defaults exactly."""
        scale, default = round(height_cm / REFERENCE_HEIGHT_CM, 3), cls()
        return cls(radius_cm=default.radius_cm * scale, bottom_cm=default.bottom_cm * scale, top_cm=default.top_cm * scale)


class ModalBank:
    """The coupled filter bank with its state; `render` turns excitation blocks into stereo blocks.

    The filters' state carries on from block to block, so that a strike rings on across them; `reset`
    silences it.

    Parameters
    ----------
    config : BankConfig or None
        The bank's geometry and physics; None: the defaults. It may be replaced, or its fields changed,
        between blocks: what depends on it is worked out again when it changes.

    Examples
    --------
    >>> bank = ModalBank(BankConfig(rings=2, per_ring=4))
    >>> x = np.zeros((480, 8)); x[0, 3] = 1.0
    >>> bank.render(x).shape
    (480, 2)
    """

    def __init__(self, config: BankConfig | None = None):
        self.config = config or BankConfig()
        self._derived_key, self._derived_values = None, ()
        self.reset()

    @property
    def n_filters(self) -> int:
        return self.config.rings * self.config.per_ring

    def positions(self) -> np.ndarray:
        """Filter centres ``(F, 3)`` in cm relative to the root, filter ``r * per_ring + k`` at ring r."""
        c = self.config
        angle = 2 * np.pi * np.arange(c.per_ring) / c.per_ring
        heights = np.linspace(c.bottom_cm, c.top_cm, c.rings)
        x = np.tile(c.radius_cm * np.cos(angle), c.rings)
        z = np.tile(c.radius_cm * np.sin(angle), c.rings)
        return np.stack([x, np.repeat(heights, c.per_ring), z], axis=1)

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``b0, a1, a2`` per filter (a1 = −2R cos ω, a2 = R²), frequencies capped below Nyquist."""
        c = self.config
        freq = (default_tuning(c.rings, c.per_ring) if c.frequencies is None else np.asarray(c.frequencies, float)).reshape(-1)
        if freq.shape != (self.n_filters,):
            raise ControlError(f"frequencies must be ({c.rings}, {c.per_ring}), got {np.shape(c.frequencies)}")
        freq = np.clip(freq, 1.0, 0.45 * c.sample_rate)
        t60 = np.full(self.n_filters, c.t60) if c.t60s is None else np.asarray(c.t60s, float).reshape(-1)
        t60 = np.clip(t60, 1e-3, 60.0)
        omega = 2 * np.pi * freq / c.sample_rate
        radius = 0.001 ** (1.0 / (t60 * c.sample_rate))
        return c.gain * (1 - radius) * 2 * np.sin(omega), -2 * radius * np.cos(omega), radius**2

    def pan(self) -> np.ndarray:
        """Equal-power stereo gains ``(F, 2)`` from each filter's angle around the dancer (+Z is right)."""
        c = self.config
        side = np.tile(np.sin(2 * np.pi * np.arange(c.per_ring) / c.per_ring), c.rings)  # -1 left .. +1 right
        p = (side + 1) * np.pi / 4
        return np.stack([np.cos(p), np.sin(p)], axis=1) / np.sqrt(c.rings * c.per_ring / 2)

    def neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices ``(F, 4)`` of each filter's left, right, lower and upper neighbour (rings closed into
        loops, the ends of the cylinder open), and ``(F, 2)`` weights that are 0 where there is none."""
        c = self.config
        r, k = np.divmod(np.arange(self.n_filters), c.per_ring)
        below, above = np.maximum(r - 1, 0), np.minimum(r + 1, c.rings - 1)
        index = np.stack(
            [
                r * c.per_ring + (k - 1) % c.per_ring,
                r * c.per_ring + (k + 1) % c.per_ring,
                below * c.per_ring + k,
                above * c.per_ring + k,
            ],
            axis=1,
        )
        return index.astype(np.int64), np.stack([r > 0, r < c.rings - 1], axis=1).astype(np.float64)

    def _derived(self) -> tuple[np.ndarray, ...]:
        """`coefficients`, `pan` and `neighbours`, worked out again only when a field they depend on has
        changed: at 48 kHz in blocks of 512 they cost about half as much as the filters themselves."""
        c = self.config
        arrays = tuple(None if a is None else np.asarray(a, float).tobytes() for a in (c.frequencies, c.t60s))
        key = (c.rings, c.per_ring, c.sample_rate, c.t60, c.gain, *arrays)
        if self._derived_key != key:
            self._derived_key, self._derived_values = key, (*self.coefficients(), self.pan(), *self.neighbours())
        return self._derived_values

    def reset(self) -> None:
        """Silence: all filter state to zero."""
        self.state = np.zeros((2, self.n_filters))  # y[n-1], y[n-2]

    def render(self, excitation: np.ndarray) -> np.ndarray:
        """Run a block: ``excitation (n, F)`` in, stereo ``(n, 2)`` in [−1, 1] out; the state carries on."""
        c = self.config
        x = np.ascontiguousarray(excitation, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_filters:
            raise ArrayError(f"excitation must be (samples, {self.n_filters}), got {x.shape}")
        if not np.isfinite(x.sum()):  # a bad sample is silence, never a NaN in the filters' state (one sum
            #                           is cheaper than a look at each sample; huge finite ones sum to inf, harmlessly)
            x = np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)
        if self.state.shape != (2, self.n_filters):
            self.reset()
        b0, a1, a2, pan, neighbours, vertical = self._derived()
        out = np.empty((len(x), 2))
        _kernel(
            x,
            b0,
            a1,
            a2,
            self.state,
            pan,
            neighbours,
            vertical,
            float(c.coupling_horizontal),
            float(c.coupling_vertical),
            max(float(c.drive), 1e-6),
            float(c.master),
            out,
        )
        self.state[np.abs(self.state) < 1e-30] = 0.0
        return out


@numba.njit(cache=True, inline="always")
def soft_clip(v):
    """tanh's Padé approximation v(27 + v²)/(27 + 9v²), exactly ±1 beyond ±3: bounded, smooth, cheap.

    Without branches (v is clamped to ±3 first, where the fraction is exactly ±1), so that the kernel's
    loops over the filters vectorise."""
    v = min(max(v, -3.0), 3.0)
    v2 = v * v
    return min(max(v * (27.0 + v2) / (27.0 + 9.0 * v2), -1.0), 1.0)  # rounding can pass 1 near ±3


def _soft_clip_array(v):
    """`soft_clip` for NumPy arrays, for the reference."""
    v = np.clip(v, -3.0, 3.0)
    return np.clip(v * (27.0 + v * v) / (27.0 + 9.0 * v * v), -1.0, 1.0)


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _kernel(x, b0, a1, a2, state, pan, neighbours, vertical, kh, kv, drive, master, out):
    """The physics, one sample at a time; see the module docstring.

    ``neighbours (F, 4)``: left, right, below, above; ``vertical (F, 2)``: 1 where below/above exist.
    Each sample is three passes over the filters, each a loop the compiler vectorises: what the filters
    send through their limiters, what each receives, and the filters' step with the stereo mix (fastmath
    lets the sums be reordered: the sound differs from strict order by about 1e-16). Measured in
    benchmarks/instrument_speed.py."""
    n_filters = b0.shape[0]
    y1, y2 = state[0], state[1]
    sent, u = np.empty(n_filters), np.empty(n_filters)
    left_of, right_of = np.ascontiguousarray(neighbours[:, 0]), np.ascontiguousarray(neighbours[:, 1])
    below, above = np.ascontiguousarray(neighbours[:, 2]), np.ascontiguousarray(neighbours[:, 3])
    k_below, k_above = kv * vertical[:, 0], kv * vertical[:, 1]
    pan_left, pan_right = np.ascontiguousarray(pan[:, 0]), np.ascontiguousarray(pan[:, 1])
    inv_drive = 1.0 / drive
    for n in range(x.shape[0]):
        for i in range(n_filters):
            sent[i] = soft_clip(drive * y1[i]) * inv_drive
        for i in range(n_filters):
            u[i] = (
                x[n, i] + kh * (sent[left_of[i]] + sent[right_of[i]]) + k_below[i] * sent[below[i]] + k_above[i] * sent[above[i]]
            )
        left = 0.0
        right = 0.0
        for i in range(n_filters):
            y = b0[i] * u[i] - a1[i] * y1[i] - a2[i] * y2[i]
            y2[i] = y1[i]
            y1[i] = y
            left += pan_left[i] * y
            right += pan_right[i] * y
        out[n, 0] = soft_clip(master * left)
        out[n, 1] = soft_clip(master * right)


def reference_render(bank: ModalBank, excitation: np.ndarray) -> np.ndarray:
    """The same physics in plain NumPy, vectorised over filters, one sample per step: the simple
    reference the compiled kernel is tested and timed against. Leaves ``bank``'s state untouched."""
    c = bank.config
    b0, a1, a2 = bank.coefficients()
    pan = bank.pan()
    y1, y2 = bank.state[0].copy(), bank.state[1].copy()
    grid = (c.rings, c.per_ring)
    out = np.empty((len(excitation), 2))
    for n in range(len(excitation)):
        sent = (_soft_clip_array(c.drive * y1) / c.drive).reshape(grid)
        u = c.coupling_horizontal * (np.roll(sent, 1, axis=1) + np.roll(sent, -1, axis=1))
        u[1:] += c.coupling_vertical * sent[:-1]
        u[:-1] += c.coupling_vertical * sent[1:]
        y = b0 * (excitation[n] + u.reshape(-1)) - a1 * y1 - a2 * y2
        y2, y1 = y1, y
        out[n] = _soft_clip_array(c.master * (y @ pan))
    return out


class Instrument:
    """The bank and the exciter together, played by a skeleton's joints frame by frame.

    Its playable state (`PARAMETERS`, the excitation kind, the exciting joints) can be changed from any
    thread (widgets, MIDI, OSC); ``watch(callback)`` is told of every change, so that each view of it
    shows what the instrument really plays; a watcher that fails is reported to ``problems`` (the engine's,
    where a page shows them) and the change stands. Without a ``bank``, the cylinder fits the dancer's
    height (`BankConfig.for_height`).
    """

    def __init__(
        self, skeleton, bank: BankConfig | None = None, excitation=None, fps: float = 50.0, problems: Problems | None = None
    ):
        self.skeleton = skeleton
        height = body_height(skeleton)
        self.bank = ModalBank(bank if bank is not None or height is None else BankConfig.for_height(height))
        self.exciter = Exciter(self.bank.positions(), excitation or ExciterConfig(), self.bank.config.sample_rate, fps)
        self.problems = problems or Problems()  # a failing watcher, a MIDI message it refused
        self.watchers = Callbacks(self.problems)
        self._lock = threading.Lock()  # the configs and the joints are swapped whole under it, a block renders under it
        joints = self.exciter.config.joints
        if excitation is None:  # the default hands and feet, those this skeleton has; else its extremities
            joints = (
                tuple(j for j in joints if j in skeleton.aliases or j in skeleton.names)
                or skeleton.site_names
                or skeleton.names[-1:]
            )
        self.set_joints(joints)
        self._defaults = {name: self.parameter(name) for name in PARAMETERS}, self.exciter.config.kind, self.exciter.config.joints
        self.bank.render(np.zeros((1, self.bank.n_filters)))  # compile (or load) the kernel now, not on frame one
        self.bank.reset()

    def watch(self, callback) -> None:
        """Call ``callback(instrument)`` after every change of a parameter, the kind or the joints."""
        self.watchers.add(callback)

    def unwatch(self, callback) -> None:
        self.watchers.remove(callback)

    def _changed(self) -> None:
        self.watchers(self)

    def play_as(self, other: "Instrument") -> None:
        """Take on ``other``'s settings now (its configs and exciting points, read whole under its lock):
        a take's own instrument follows the live one frame by frame."""
        with other._lock:
            settings = other.bank.config, other.exciter.config, other.points
        with self._lock:
            self.bank.config, self.exciter.config, self.points = settings

    def set_joints(self, names) -> None:
        """Which joints (or sites) excite the filters, by name (common names work); none: the filters
        are struck by nothing and only ring out."""
        try:
            points = [self.skeleton.index(name) for name in names]
        except SkeletonError as exc:
            raise ControlError(str(exc)) from None
        with self._lock:
            self.exciter.config, self.points = replace(self.exciter.config, joints=tuple(names)), points
        self._changed()

    def parameter(self, name: str) -> float:
        """The value of one of `PARAMETERS` now."""
        p = PARAMETERS[name]
        return getattr(getattr(self, p.owner).config, name)

    def set_parameter(self, name: str, value: float) -> None:
        """Set one of `PARAMETERS`, clamped to its range; takes effect at the next block."""
        if name not in PARAMETERS:
            raise ControlError(f"unknown instrument parameter {name!r}; parameters: {', '.join(PARAMETERS)}")
        p = PARAMETERS[name]
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = float("nan")
        if not np.isfinite(number):
            raise ControlError(f"instrument parameter {name} must be a finite number, got {value!r}")
        self._swap(p.owner, **{name: min(max(number, p.low), p.high)})
        self._changed()

    def set_kind(self, kind: str) -> None:
        """The excitation: one of `excitation.KINDS` (impulse, chain, noise); `ExciterConfig` refuses any other."""
        self._swap("exciter", kind=kind)
        self._changed()

    def reset(self) -> None:
        """Every parameter, the kind and the joints back to how the instrument was made; the filters silenced."""
        values, kind, joints = self._defaults
        for name, value in values.items():
            self._swap(PARAMETERS[name].owner, **{name: value})
        self._swap("exciter", kind=kind)
        self.set_joints(joints)
        with self._lock:
            self.bank.reset()

    def _swap(self, owner: str, **changes) -> None:
        """Replace the bank's or the exciter's config by a copy with ``changes``, under the lock: a block
        being rendered on the clock's thread sees the old config or the new, never half of each."""
        part = getattr(self, owner)
        with self._lock:
            part.config = replace(part.config, **changes)

    def render(self, positions: np.ndarray) -> np.ndarray:
        """Stereo audio for point positions ``(frames, P, 3)`` (cm, relative to the root)."""
        with self._lock:
            return self.bank.render(self.exciter.render(np.asarray(positions)[:, self.points]))


def pcm16(audio: np.ndarray) -> np.ndarray:
    """Audio in [−1, 1] as 16-bit PCM samples (the WAV that every reader and DAW opens)."""
    return np.round(np.clip(np.asarray(audio), -1.0, 1.0) * 32767).astype(np.int16)


def save_wav(audio: np.ndarray, path, sample_rate: int = 48_000) -> None:
    """Write ``audio (n, 2)`` as a 16-bit stereo WAV file (``path`` may be a file object)."""
    wavfile.write(path, sample_rate, pcm16(audio))


def play(
    positions: np.ndarray, skeleton, bank: BankConfig | None = None, excitation=None, fps: float = 50.0, block_frames: int = 4
) -> tuple[np.ndarray, dict]:
    """Render the instrument played by a whole motion's positions; return ``(audio (n, 2), stats)``.

    ``stats``: ``audio_rtf`` (seconds of audio per second of wall time), ``excitations`` (strikes),
    ``peak`` (largest absolute sample) and ``filters_excited`` (distinct filters struck).
    """
    instrument = Instrument(skeleton, bank, excitation, fps)
    began = time.perf_counter()
    blocks = [instrument.render(positions[k : k + block_frames]) for k in range(0, len(positions), block_frames)]
    audio = np.concatenate(blocks) if blocks else np.zeros((0, 2))
    wall = time.perf_counter() - began
    exciter = instrument.exciter
    return audio, {
        "audio_rtf": float(len(audio) / instrument.bank.config.sample_rate / max(wall, 1e-9)),
        "excitations": exciter.strikes,
        "peak": float(np.abs(audio).max()) if len(audio) else 0.0,
        "filters_excited": len(exciter.struck),
    }
