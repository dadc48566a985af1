"""How the dancer plays the instrument (docs/design.md §6): joints near a filter excite it.

Each video frame (50 fps) the exciting joints' positions (cm, relative to the root) are compared with
the filters' centres. Within ``radius_cm`` a filter's strength is ``(1 − d / radius)^curve`` (the
nearest joint counts). A filter that a joint has just come near is *struck*: an impulse, a chain of
impulses (``chain_count`` at ``chain_rate`` Hz), or pink noise whose envelope rises with ``attack`` while
a joint stays near and falls with ``release`` after it leaves. Every strike is kept as an `Event` so
that a view can light the filter up.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import ControlError

__all__ = ["ExciterConfig", "Exciter", "Event", "KINDS"]

KINDS = ("impulse", "chain", "noise")
# a third-order pink (1/f) noise filter, as in Faust's no.pink_filter
_PINK_B = np.array([0.049922035, -0.095993537, 0.050612699, -0.004408786])
_PINK_A = np.array([1.0, -2.494956002, 2.017265875, -0.522189400])


@numba.njit(cache=True)
def _add_noise(out, columns, white, pink_state, target, envelope, rise, fall, gain):
    """``out[:, columns[k]] += gain · pink(white[:, k]) · envelope``, column by column, in one pass.

    The pink filter above runs in transposed direct form II, as `scipy.signal.lfilter` runs it, its
    state ``(3, K)`` carried from block to block. The envelope is a one-pole follower of each frame's
    strength ``target (frames, K)``, rising with ``rise`` and falling with ``fall`` (what is left of the
    gap after each sample of a frame, ``(per_frame,)``: closed form within a frame, where the strength is
    constant); ``envelope (K,)`` holds where it ended. Fused, so that no block-sized temporary is made."""
    b0, b1, b2, b3 = _PINK_B[0], _PINK_B[1], _PINK_B[2], _PINK_B[3]
    a1, a2, a3 = _PINK_A[1], _PINK_A[2], _PINK_A[3]
    per_frame = len(rise)
    for k in range(len(columns)):
        col = columns[k]
        s0, s1, s2 = pink_state[0, k], pink_state[1, k], pink_state[2, k]
        e = envelope[k]
        for f in range(target.shape[0]):
            goal = target[f, k]
            left = rise if goal > e else fall
            start = e
            for i in range(per_frame):
                n = f * per_frame + i
                x = white[n, k]
                y = b0 * x + s0
                s0 = b1 * x - a1 * y + s1
                s1 = b2 * x - a2 * y + s2
                s2 = b3 * x - a3 * y
                e = goal + (start - goal) * left[i]
                out[n, col] += gain * y * e
        pink_state[0, k], pink_state[1, k], pink_state[2, k] = s0, s1, s2
        envelope[k] = e


@dataclass
class ExciterConfig:
    joints: tuple[str, ...] = ("right_hand", "left_hand", "right_foot", "left_foot")
    radius_cm: float = 25.0
    curve: float = 1.0  # exponent of the distance → strength curve
    kind: str = "impulse"
    amplitude: float = 1.0
    strike_gain: float = 10000.0  # impulses and chains: a resonator of unit peak gain rings at 2(1 − R) per unit
    noise_level: float = 300.0  # pink noise: a narrow resonance passes little of it
    chain_rate: float = 20.0  # Hz
    chain_count: int = 4
    attack: float = 0.02  # s
    release: float = 0.3  # s

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ControlError(f"excitation kind must be one of {', '.join(KINDS)}, got {self.kind!r}")


@dataclass(frozen=True)
class Event:
    """A strike: ``filter`` index, ``sample`` (since the exciter started), ``strength`` in (0, 1], and
    ``joint``, the exciting joint nearest the filter (by the name in ``ExciterConfig.joints``)."""

    filter: int
    sample: int
    strength: float
    joint: str = ""


@dataclass
class Exciter:
    """Turns joint positions per frame into per-filter excitation signals, block by block."""

    KEEP_EVENTS = 10_000

    filter_positions: np.ndarray  # (F, 3) cm
    config: ExciterConfig = field(default_factory=ExciterConfig)
    sample_rate: int = 48_000
    fps: float = 50.0
    seed: int = 0

    def __post_init__(self):
        n = len(self.filter_positions)
        self._near = np.zeros(n, dtype=bool)
        self._envelope = np.zeros(n)
        self._pending: list[tuple[int, int, float]] = []  # chain impulses still to come: (filter, sample, amp)
        self._pink_state = np.zeros((len(_PINK_A) - 1, n))
        self._rng = np.random.default_rng(self.seed)
        self.clock = 0  # samples rendered so far
        self.events: deque[Event] = deque(maxlen=self.KEEP_EVENTS)  # the latest strikes (a show makes millions)
        self.strikes = 0  # strikes since the start
        self.struck: set[int] = set()  # every filter struck since the start

    def strengths(self, points: np.ndarray) -> np.ndarray:
        """Strength ``(F,)`` of each filter for joint positions ``points (K, 3)``."""
        return self._nearest(points)[0]

    def _nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each filter's strength ``(F,)`` and which of the ``points`` is nearest it ``(F,)``."""
        c = self.config
        points = np.asarray(points).reshape(-1, 3)
        if not len(points):  # no exciting joint: nothing is struck, the filters only ring out
            return np.zeros(len(self.filter_positions)), np.zeros(len(self.filter_positions), dtype=int)
        distances = np.linalg.norm(self.filter_positions[:, None] - points[None], axis=-1)
        nearest = distances.argmin(axis=1)
        d = distances[np.arange(len(nearest)), nearest]
        return np.where(d < c.radius_cm, np.clip(1 - d / c.radius_cm, 0, 1) ** c.curve, 0.0), nearest

    def render(self, points_per_frame: np.ndarray) -> np.ndarray:
        """Excitation ``(frames · fs / fps, F)`` for exciting-joint positions ``(frames, K, 3)``."""
        c = self.config
        frames = np.asarray(points_per_frame, dtype=np.float64)
        per_frame = int(round(self.sample_rate / self.fps))
        n_filters = len(self.filter_positions)
        out = np.zeros((len(frames) * per_frame, n_filters))
        target = np.zeros((len(frames), n_filters))
        for f, points in enumerate(frames):
            strength, nearest = self._nearest(points) if np.isfinite(points).all() else (np.zeros(n_filters), None)
            start = f * per_frame
            struck = np.flatnonzero((strength > 0) & ~self._near)
            for i in struck:
                joint = c.joints[nearest[i]] if nearest[i] < len(c.joints) else ""
                self.events.append(Event(int(i), self.clock + start, float(strength[i]), joint))
                self.strikes += 1
                self.struck.add(int(i))
                if c.kind == "impulse":
                    out[start, i] += c.amplitude * c.strike_gain * strength[i]
                elif c.kind == "chain":
                    step = int(round(self.sample_rate / max(c.chain_rate, 1e-3)))
                    amp = c.amplitude * c.strike_gain * strength[i]
                    self._pending += [(int(i), self.clock + start + k * step, amp) for k in range(c.chain_count)]
            self._near = strength > 0
            target[f] = strength
        if self._pending:
            end = self.clock + len(out)
            for i, sample, amp in [p for p in self._pending if p[1] < end]:
                out[sample - self.clock, i] += amp
            self._pending = [p for p in self._pending if p[1] >= end]
        if c.kind == "noise":  # only where a joint is near or a release is still sounding
            active = np.flatnonzero(target.any(axis=0) | (self._envelope > 1e-9))
            if len(active):
                white = self._rng.standard_normal((len(out), len(active)), dtype=np.float32)
                state, envelope = np.ascontiguousarray(self._pink_state[:, active]), self._envelope[active]
                steps = np.arange(1, per_frame + 1)
                rise = np.exp(-steps / (max(c.attack, 1e-4) * self.sample_rate))
                fall = np.exp(-steps / (max(c.release, 1e-4) * self.sample_rate))
                _add_noise(
                    out,
                    active,
                    white,
                    state,
                    np.ascontiguousarray(target[:, active]),
                    envelope,
                    rise,
                    fall,
                    float(c.amplitude * c.noise_level),
                )
                self._pink_state[:, active], self._envelope[active] = state, envelope
            else:
                self._envelope[:] = 0.0
        self.clock += len(out)
        return out
