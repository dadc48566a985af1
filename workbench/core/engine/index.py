"""The KD-tree index of joint position control (docs/design.md §5).

Every window of a recording is encoded once and stored with the controlled joint's position (the mean
over the window's frames, cm, relative to the root, world axes). A query returns the mean encoding of
the ``png`` windows whose joint position is nearest a point. Built once per (model, recording, joint)
and cached on disk under a key made of all three, so a changed model or recording is never served a
stale index.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..model.trained import Model, model_fingerprint
from ..motion.motion import Motion, windows

__all__ = ["LatentIndex", "cache_dir", "window_positions"]


def cache_dir() -> Path:
    """Where indices are cached: ``$PUPPETEER_CACHE`` or ``~/.cache/puppeteering-workbench``."""
    return Path(os.environ.get("PUPPETEER_CACHE") or Path.home() / ".cache" / "puppeteering-workbench")


def motion_fingerprint(motion: Motion) -> str:
    """Changes whenever a rotation, the skeleton's offsets or the frame rate changes."""
    h = hashlib.sha256()
    for array in (motion.rotations, motion.skeleton.offsets, np.array([motion.fps])):
        h.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    h.update("|".join(motion.skeleton.names).encode())
    return h.hexdigest()


def window_positions(positions: np.ndarray, seq_len: int) -> np.ndarray:
    """Mean of each window's frames: ``positions (T, ..., 3)`` → ``(T - L + 1, ..., 3)``."""
    csum = np.concatenate([np.zeros_like(positions[:1]), np.cumsum(positions, axis=0)])
    return (csum[seq_len:] - csum[:-seq_len]) / seq_len


class LatentIndex:
    """Encodings of every window of a recording, searchable by one joint's position."""

    def __init__(self, model: Model, motion: Motion, joint: str, cache: bool = True):
        self.joint = joint
        self.point = motion.skeleton.index(joint)
        seq_len = model.config.seq_len
        key = hashlib.sha256(
            f"{model_fingerprint(model)}|{motion_fingerprint(motion)}|{motion.skeleton.names[self.point]}|{seq_len}".encode()
        ).hexdigest()[:32]
        self.path = cache_dir() / "index" / f"{key}.npz"
        self.from_cache = False
        if cache and self.path.is_file():
            try:
                with np.load(self.path, allow_pickle=False) as data:
                    self.encodings, self.positions = data["encodings"], data["positions"]
                self.from_cache = True
            except (OSError, ValueError, KeyError):
                pass  # a damaged cache file is rebuilt below
        if not self.from_cache:
            self.encodings = model.encode(windows(motion.rotations, seq_len))
            self.positions = window_positions(motion.positions()[:, self.point], seq_len)
            if cache:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                fd, partial = tempfile.mkstemp(dir=self.path.parent, suffix=".tmp.npz")  # one per writer: threads, processes
                with os.fdopen(fd, "wb") as f:
                    np.savez(f, encodings=self.encodings, positions=self.positions)
                os.replace(partial, self.path)
        self.tree = cKDTree(self.positions)

    def __len__(self) -> int:
        return len(self.encodings)

    def mean_encoding(self, point, png: int) -> np.ndarray:
        """Mean latent ``(D,)`` of the ``png`` windows whose joint position is nearest ``point`` (cm)."""
        _, idx = self.tree.query(np.asarray(point, dtype=np.float64), k=png)
        return self.encodings[np.atleast_1d(idx)].mean(axis=0)
