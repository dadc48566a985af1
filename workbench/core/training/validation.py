"""The validation split and its measures, torch-free: `train` splits with them and `fitting` validates each
epoch with them.

The validation split is the last part of every clip, in time, so that no validation frame is ever seen in
training (random splits of overlapping windows leak).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import MotionFileError, TrainingError
from ..model.trained import Model
from ..motion.motion import Motion
from ..quat import namespace, quat_angle

__all__ = ["evaluate", "reconstruction_errors", "split_by_time"]


def split_by_time(motion: Motion, seq_len: int, val_fraction: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """Frame ranges ``[a, b)`` of the training and validation parts: the validation part is the end."""
    cut = int(round(motion.n_frames * (1 - val_fraction)))
    if val_fraction > 0:
        cut = min(cut, motion.n_frames - seq_len)
    if cut < seq_len:
        need = seq_len * (2 if val_fraction > 0 else 1)
        raise MotionFileError(
            motion.source,
            f"too short to train on: {motion.n_frames} frames are too few for windows of "
            f"{seq_len} on both sides of the split; give at least {need} frames "
            f"({need / motion.fps:.2f} s)",
        )
    return (0, cut), (cut, motion.n_frames)


def reconstruction_errors(decoded, windows, positions) -> tuple[float, float]:
    """The mean position error (cm, every point, relative to the root; ``positions``: the skeleton's forward
    kinematics) and the mean rotation error (degrees, every joint) of ``decoded`` windows against the recorded
    ``windows``: the one formula of `evaluate` (NumPy, the model as it plays) and of the training's validation
    after each epoch (torch, the network as it trains)."""
    xp = namespace(decoded, windows)
    pos_err = xp.mean(xp.linalg.vector_norm(positions(decoded) - positions(windows), axis=-1))
    return float(pos_err), float(xp.mean(quat_angle(decoded, windows))) * 180 / math.pi


def evaluate(model: Model, motion_windows: np.ndarray) -> dict:
    """Metrics of the autoencoded windows: mean position error (cm, every point, relative to the root),
    mean rotation error (degrees, every joint), and the latents' mean and standard deviation per dimension."""
    if len(motion_windows) == 0:
        raise TrainingError(f"no windows of {model.config.seq_len} frames to evaluate")
    z = model.encode(motion_windows)
    out = model.decode(z)
    pos_err, rot_err = reconstruction_errors(out, motion_windows, model.positions)
    return {
        "windows": int(len(motion_windows)),
        "position_error_cm": pos_err,
        "rotation_error_deg": rot_err,
        "latent_mean": [round(float(v), 4) for v in z.mean(0)],
        "latent_std": [round(float(v), 4) for v in z.std(0)],
    }
