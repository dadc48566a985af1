"""Sequence blending (Granular Dance): decoded pose sequences overlap-added into an endless stream.

Each new sequence of length L starts H frames after the previous one. Where sequences overlap, every
joint's rotation is SLERPed toward the new sequence by the new window weight over the accumulated weight,
so the result is a normalised, window-weighted running mean on the sphere: consecutive windows of one
motion come out as that motion, whatever the hop. The window is a Hann window sampled between its
zeros, sin²(π(k + ½)/L): no frame gets zero weight, and at H = L/2 the weights sum to one.

Where consecutive decoded windows disagree, the blend turns the disagreement into a wobble with the hop's
period (12.5 Hz at 50 fps and hop 4). `HopNotch`, which the engine puts after the blender, takes that
frequency out of the stream and leaves the dance's own (below 6 Hz) as it is (docs/design.md §2).
"""

from __future__ import annotations

import numpy as np

from ..errors import ArrayError, ControlError
from ..quat import quat_conj, quat_make_continuous, quat_mul, quat_slerp_shortest

__all__ = ["hann_window", "StreamBlender", "HopNotch", "blend_sequences"]


def hann_window(length: int) -> np.ndarray:
    """Weights ``(length,)`` of the blending window, all positive."""
    return np.sin(np.pi * (np.arange(length) + 0.5) / length) ** 2


class StreamBlender:
    """Streaming overlap-add of pose sequences ``(L, J, 4)``: push one, take the finished frames.

    Examples
    --------
    >>> blender = StreamBlender(length=8, hop=4)
    >>> frames = blender.push(np.tile([1.0, 0, 0, 0], (8, 2, 1)))
    >>> frames.shape
    (4, 2, 4)
    """

    def __init__(self, length: int = 8, hop: int = 4):
        if not 1 <= hop <= length:
            raise ControlError(f"hop must be between 1 and the sequence length {length}, got {hop!r}")
        self.length, self.hop = length, hop
        self.window = hann_window(length)
        self.reset()

    def push(self, sequence) -> np.ndarray:
        """Blend ``sequence (L, J, 4)`` in at the next hop; return the ``H`` frames that are now final."""
        seq = np.asarray(sequence, dtype=np.float64)
        if seq.ndim != 3 or seq.shape[0] != self.length or seq.shape[2] != 4:
            raise ArrayError(f"sequence must be ({self.length}, J, 4), got {seq.shape}")
        if self._pending is not None and self._pending.shape[1] != seq.shape[1]:
            raise ArrayError(f"sequence has {seq.shape[1]} joints, the stream has {self._pending.shape[1]}")
        seq = self._continued(seq)
        if self._pending is None:
            self._pending = seq.copy()
            self._weight = self.window.copy()
        else:
            total = self._weight + self.window
            share = (self.window / total)[:, None]
            empty = (self._weight == 0)[:, None, None]
            self._pending = np.where(empty, seq, quat_slerp_shortest(self._pending, seq, share))
            self._weight = total
        done = self._pending[: self.hop].copy()
        self._pending = np.concatenate([self._pending[self.hop :], self._pending[-1:].repeat(self.hop, 0)])
        self._weight = np.concatenate([self._weight[self.hop :], np.zeros(self.hop)])
        return done

    def _continued(self, seq: np.ndarray) -> np.ndarray:
        """``seq`` sign-continuous in time and, joint by joint, in the stream's hemisphere."""
        seq = quat_make_continuous(seq)
        if self._pending is None:
            return seq
        return seq * np.where((seq[0] * self._pending[0]).sum(-1) < 0, -1.0, 1.0)[None, :, None]

    def disagreement(self, sequence) -> np.ndarray:
        """Per joint ``(J, 4)``, the rotation that turns ``sequence (L, J, 4)`` onto the stream where the two
        overlap (its first L − H frames and the pending ones, each frame weighted as much as both windows
        weigh there); the identity before the first push and at H = L, where nothing overlaps."""
        seq = np.asarray(sequence, dtype=np.float64)
        turn = np.zeros(seq.shape[1:])
        turn[:, 0] = 1.0
        n = self.length - self.hop
        if self._pending is None or n == 0:
            return turn
        turns = quat_mul(self._pending[:n], quat_conj(seq[:n]))
        turns = turns * np.copysign(1.0, turns[..., :1])  # one hemisphere, so that the mean is a mean of rotations
        mean = ((self._weight[:n] * self.window[:n])[:, None, None] * turns).sum(0)
        return mean / np.linalg.norm(mean, axis=-1, keepdims=True)

    def flush(self) -> np.ndarray:
        """The frames still pending after the last push (``L - H`` of them); the stream starts anew."""
        rest = np.empty((0, 0, 4)) if self._pending is None else self._pending[: self.length - self.hop].copy()
        self.reset()
        return rest

    def reset(self) -> None:
        """Forget the pending frames: the next push starts a new stream."""
        self._pending = None  # (L, J, 4): the frames not yet finished
        self._weight = np.zeros(self.length)


class HopNotch:
    """A second-order notch filter at the hop frequency on a stream of rotations ``(T, J, 4)``, frame by frame.

    Each quaternion component goes through y[n] = g (x[n] − 2c x[n−1] + x[n−2]) + 2rc y[n−1] − r² y[n−2],
    with c = cos(2π / hop): zero gain at the hop frequency, gain one at rest (g), poles at radius ``pole``
    (nearer one: a narrower notch that rings longer). At 0.75 and hop 4 it passes 97 % or more of every
    frequency up to 6 Hz and delays slow motion by 0.28 frames. Inputs are brought into the hemisphere of
    the frame before, outputs renormalised. Hop 1 has no wobble frequency (every frame is a new window's):
    the filter then passes the stream unchanged, as it does with ``pole=None`` (the paper's blend alone).

    Examples
    --------
    >>> t = np.arange(40)
    >>> angle = np.radians(5) * np.sin(np.pi * t / 2)  # a joint twitching 5° each way, once a hop
    >>> wobble = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t], -1)[:, None]
    >>> still = HopNotch(hop=4)(wobble)
    >>> print(f"{np.degrees(2 * np.arcsin(np.abs(still[-8:, 0, 1]))).max():.2f}°")
    0.00°
    """

    def __init__(self, hop: int = 4, pole: float | None = 0.75):
        if pole is not None and not 0 <= pole < 1:
            raise ControlError(f"the notch's pole must be in [0, 1) or None, got {pole!r}")
        c = np.cos(2 * np.pi / hop)
        self.hop, self.pole = hop, pole
        self.passes = hop == 1 or pole is None
        if not self.passes:
            gain = (1 - 2 * pole * c + pole**2) / (2 - 2 * c)
            self.b = gain * np.array([1.0, -2 * c, 1.0])
            self.a = np.array([2 * pole * c, -(pole**2)])
        self.reset()

    def __call__(self, rotations) -> np.ndarray:
        """The next frames ``(T, J, 4)`` of the stream, filtered."""
        x_all = np.asarray(rotations, dtype=np.float64)
        if self.passes or len(x_all) == 0:
            return x_all
        if self._x1 is None:  # at rest on the first frame: no start-up transient
            self._x1 = self._x2 = self._y1 = self._y2 = x_all[0].copy()
        (b0, b1, b2), (a1, a2) = self.b, self.a
        out = np.empty_like(x_all)
        for t, x in enumerate(x_all):
            x = x * np.copysign(1.0, (x * self._x1).sum(-1))[:, None]
            out[t] = b0 * x + b1 * self._x1 + b2 * self._x2 + a1 * self._y1 + a2 * self._y2
            self._x1, self._x2, self._y1, self._y2 = x, self._x1, out[t], self._y1
        return out / np.linalg.norm(out, axis=-1, keepdims=True)

    def reset(self) -> None:
        """Forget the past frames: the next call starts a new stream."""
        self._x1 = self._x2 = self._y1 = self._y2 = None  # (J, 4): the last two inputs and outputs


def blend_sequences(sequences, hop: int = 4) -> np.ndarray:
    """Offline form: sequences ``(N, L, J, 4)`` → one stream ``((N - 1) H + L, J, 4)``."""
    sequences = np.asarray(sequences, dtype=np.float64)
    if sequences.ndim != 4 or len(sequences) == 0:
        raise ArrayError(f"sequences must be (N, L, J, 4) with N >= 1, got {sequences.shape}")
    blender = StreamBlender(sequences.shape[1], hop)
    return np.concatenate([blender.push(s) for s in sequences] + [blender.flush()])
