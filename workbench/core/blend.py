"""Sequence blending (Granular Dance): decoded pose sequences overlap-added into an endless stream.

Each new sequence of length L starts H frames after the previous one. Where sequences overlap, every
joint's rotation is SLERPed toward the new sequence by the new window weight over the accumulated weight,
so the result is a normalised, window-weighted running mean on the sphere: consecutive windows of one
motion come out as that motion, whatever the hop. The window is a Hann window sampled between its
zeros, sin²(π(k + ½)/L): no frame gets zero weight, and at H = L/2 the weights sum to one.
"""

from __future__ import annotations

import numpy as np

from .quat import quat_make_continuous, quat_slerp_shortest

__all__ = ["hann_window", "StreamBlender", "blend_sequences"]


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
            raise ValueError(f"hop must be between 1 and the sequence length {length}, got {hop}")
        self.length, self.hop = length, hop
        self.window = hann_window(length)
        self.reset()

    def push(self, sequence) -> np.ndarray:
        """Blend ``sequence (L, J, 4)`` in at the next hop; return the ``H`` frames that are now final."""
        seq = np.asarray(sequence, dtype=np.float64)
        if seq.ndim != 3 or seq.shape[0] != self.length or seq.shape[2] != 4:
            raise ValueError(f"sequence must be ({self.length}, J, 4), got {seq.shape}")
        if self._pending is not None and self._pending.shape[1] != seq.shape[1]:
            raise ValueError(f"sequence has {seq.shape[1]} joints, the stream has {self._pending.shape[1]}")
        seq = quat_make_continuous(seq)
        if self._pending is None:
            self._pending = seq.copy()
            self._weight = self.window.copy()
        else:
            # keep the stream sign-continuous: bring the new sequence into the stream's hemisphere
            seq = seq * np.where((seq[0] * self._pending[0]).sum(-1) < 0, -1.0, 1.0)[None, :, None]
            total = self._weight + self.window
            share = (self.window / total)[:, None]
            empty = (self._weight == 0)[:, None, None]
            self._pending = np.where(empty, seq, quat_slerp_shortest(self._pending, seq, share))
            self._weight = total
        done = self._pending[: self.hop].copy()
        self._pending = np.concatenate([self._pending[self.hop :], self._pending[-1:].repeat(self.hop, 0)])
        self._weight = np.concatenate([self._weight[self.hop :], np.zeros(self.hop)])
        return done

    def flush(self) -> np.ndarray:
        """The frames still pending after the last push (``L - H`` of them); the stream starts anew."""
        rest = np.empty((0, 0, 4)) if self._pending is None else self._pending[: self.length - self.hop].copy()
        self.reset()
        return rest

    def reset(self) -> None:
        """Forget the pending frames: the next push starts a new stream."""
        self._pending = None  # (L, J, 4): the frames not yet finished
        self._weight = np.zeros(self.length)


def blend_sequences(sequences, hop: int = 4) -> np.ndarray:
    """Offline form: sequences ``(N, L, J, 4)`` → one stream ``((N - 1) H + L, J, 4)``."""
    sequences = np.asarray(sequences, dtype=np.float64)
    if sequences.ndim != 4 or len(sequences) == 0:
        raise ValueError(f"sequences must be (N, L, J, 4) with N >= 1, got {sequences.shape}")
    blender = StreamBlender(sequences.shape[1], hop)
    return np.concatenate([blender.push(s) for s in sequences] + [blender.flush()])
