"""The KD-tree index of joint position control (docs/design.md §5).

Every window of a recording is encoded once and stored with the controlled joint's position (the mean
over the window's frames, cm, relative to the root, world axes), and with what the model draws of it
again: where its decoding puts that joint, and how far the decoding lies from the recorded window. A
query returns the mean encoding of the ``png`` windows whose joint position is nearest a point (the
paper's), or of those among the nearest that the model draws best with the joint there (the grip's).
Built once per (model, recording, joint) and cached on disk under a key made of all three, so a changed
model or recording is never served a stale index.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..fk import forward_kinematics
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


def drawn(model: Model, skeleton, recorded: np.ndarray, point: int, encodings: np.ndarray, batch: int = 1024):
    """What the model draws again of each window of a recording, whose points are at ``recorded (T, P, 3)``
    (`Motion.positions`; each frame's worked out once, though it lies in seq_len windows), from the windows'
    ``encodings``: where the decoding puts ``point`` (``(N, 3)``, as `window_positions`) and how far the
    decoding lies from the recorded window (``(N,)``, cm: the root mean square over the points, averaged
    over the frames)."""
    seq_len = model.config.seq_len
    joint, error = [], []
    for first in range(0, len(encodings), batch):
        rotations = model.decode(encodings[first : first + batch]).astype(np.float64)
        decoded = forward_kinematics(rotations, skeleton.offsets, skeleton.parents)
        original = windows(recorded[first : first + len(decoded) + seq_len - 1], seq_len)
        joint.append(decoded[:, :, point].mean(axis=1))
        error.append(np.sqrt(((decoded - original) ** 2).sum(-1).mean(-1)).mean(-1))
    return np.concatenate(joint or [np.empty((0, 3))]), np.concatenate(error or [np.empty(0)])


class LatentIndex:
    """Encodings of every window of a recording, searchable by one joint's position."""

    #: the grip chooses among this many windows nearest the target by the recorded joint (`grip_encoding`)
    GRIP_CANDIDATES = 16
    #: what a centimetre of the joint's way left to the limb weighs against one of the decoding's error: the
    #: limb moves the hand and what hangs from it (about a sixth of a body's points, so ~0.4 of the rms)
    LIMB_WEIGHT = 0.5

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
                    self.drawn_positions, self.drawn_error = data["drawn_positions"], data["drawn_error"]
                self.from_cache = True
            except (OSError, ValueError, KeyError):
                pass  # a damaged cache file is rebuilt below
        if not self.from_cache:
            self.encodings = model.encode(windows(motion.rotations, seq_len))
            recorded = motion.positions()
            self.positions = window_positions(recorded[:, self.point], seq_len)
            self.drawn_positions, self.drawn_error = drawn(model, motion.skeleton, recorded, self.point, self.encodings)
            if cache:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                fd, partial = tempfile.mkstemp(dir=self.path.parent, suffix=".tmp.npz")  # one per writer: threads, processes
                with os.fdopen(fd, "wb") as f:
                    np.savez(
                        f,
                        encodings=self.encodings,
                        positions=self.positions,
                        drawn_positions=self.drawn_positions,
                        drawn_error=self.drawn_error,
                    )
                os.replace(partial, self.path)
        self.tree = cKDTree(self.positions)

    def __len__(self) -> int:
        return len(self.encodings)

    def mean_encoding(self, point, png: int) -> np.ndarray:
        """Mean latent ``(D,)`` of the ``png`` windows whose joint position is nearest ``point`` (cm)."""
        _, idx = self.tree.query(np.asarray(point, dtype=np.float64), k=png)
        return self.encodings[np.atleast_1d(idx)].mean(axis=0)

    def grip_encoding(self, point, png: int) -> np.ndarray:
        """Mean latent ``(D,)`` of the ``png`` windows, of the `GRIP_CANDIDATES` (at least ``png``) nearest
        ``point`` by the recorded joint, that the model draws best with its joint there: the least
        `LIMB_WEIGHT` × the way from the drawn joint to ``point`` + the decoding's error. On a model of the
        CMU files the nearest recorded window's decoding left the hand 4 cm from such targets for the limb
        to finish, and the windows' decodings lie 1.8-5.8 cm from their recordings (p10-p90), so the body
        held there strayed further from every recorded pose than the plain stream (docs/results.md, *The
        grip's window*)."""
        point = np.asarray(point, dtype=np.float64)
        _, idx = self.tree.query(point, k=min(len(self), max(self.GRIP_CANDIDATES, png)))
        idx = np.atleast_1d(idx)
        cost = self.LIMB_WEIGHT * np.linalg.norm(self.drawn_positions[idx] - point, axis=1) + self.drawn_error[idx]
        return self.encodings[idx[np.argsort(cost, kind="stable")[:png]]].mean(axis=0)
