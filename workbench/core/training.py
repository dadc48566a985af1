"""Training the autoencoder: its settings, windows split by time, the metrics; the torch loop itself
(the two players, early stopping, checkpoints) is `workbench.core.fitting`, imported only to train.

The validation split is the last part of every clip, in time, so that no validation frame is ever seen
in training (random splits of overlapping windows leak). The weights kept are those of the epoch that
validated best. Deterministic for a seed on one machine; resumable from the checkpoint it writes.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import deepmimic
from .errors import ConfigError, MotionFileError, TrainingError, number, require_torch, whole
from .model import ModelConfig
from .model_file import Model, check_motion_fits, save_model
from .motion import Motion, load_motion, windows
from .perform import alignment_for
from .quat import quat_angle

__all__ = ["TrainConfig", "split_by_time", "train", "evaluate"]


@dataclass
class TrainConfig:
    """How to train; saved in the model card next to the model's own config.

    The defaults are sized for "record in the morning, puppeteer after lunch": five minutes of mocap,
    mirrored, trains in about 13 minutes on this project's 2-core CPU and validates as well as 200 full
    epochs (benchmarks/train_speed.py measures both; models/README.md has the figures). What the model
    learns grows with the number of batches far more than with their size, so the speed comes from
    cheap batches and from not passing over the same frames more often than it helps.
    """

    epochs: int | None = None  # at most this many epochs; None: sized by the data (see `max_epochs`)
    passes: int = 200  # with epochs None: at most this many passes over every training window, as before #15,
    windows_seen: int = 1_600_000  # and at most this many windows in all (12.5-13.3 minutes on 2 quiet cores: models/README.md)
    patience: float = 0.5  # stop when the validation error has not improved for this share of the epochs (0: never):
    #                        while the learning rate is high a run that went on learning went 54 of 217 epochs
    #                        without a new best, so only a longer stretch means learning has ended
    window_stride: int = 4  # an epoch trains on one window in this many, drawn anew each epoch: consecutive
    #                         windows share 7 of 8 frames, so a quarter of them shows every frame twice
    batch_size: int = 32  # larger batches learned no more per batch and cost more each (benchmarks/train_speed.py)
    lr: float = 2e-3  # on five minutes of mocap in as many batches: 1e-3 validated 3.98 cm, 2e-3 3.77, 3e-3 3.93
    lr_final: float = 2e-5  # the learning rate decays from lr to this over the epochs (cosine)
    lr_discriminator: float = 5e-4  # 2e-3 made the game unstable, except with ModelConfig.w_penalty (models/README.md)
    discriminator_steps: int = 1  # discriminator updates per autoencoder update
    val_fraction: float = 0.15  # the end of every clip held out for validation, this share of its frames
    mirror: bool = True  # add every clip mirrored left/right
    yaw_augment: bool = False  # turn each training window about the vertical by a random angle
    joint_swap: float = 0.5  # share of windows in which one joint's rotations come from another window
    seed: int = 0  # of the weights' initialisation, the windows drawn and the augmentations
    checkpoint_every: int = 10  # epochs between checkpoints (a stopped run resumes from the last)
    threads: int = 1  # torch threads: a batch's tensors are too small to share out (two threads were slower at
    #                   batch 32, and far slower when other work used the cores), and the other cores stay free
    device: str = "auto"  # "cpu", "cuda" or "auto" (CUDA when present)
    sources: list[str] = field(default_factory=list)

    def __post_init__(self):
        ConfigError.check(self, {
            "epochs": (lambda v: v is None or whole(1)[0](v), "must be None (sized by the data) or a whole number of at least 1"),
            **{name: whole(1) for name in ("passes", "windows_seen", "window_stride", "batch_size", "checkpoint_every", "threads")},
            "discriminator_steps": whole(0),
            "patience": number(0.0),
            **{name: number(0.0, above=True) for name in ("lr", "lr_final", "lr_discriminator")},
            "val_fraction": number(0.0, most=0.9),
            "joint_swap": number(0.0, most=1.0),
            "device": (lambda v: isinstance(v, str) and re.fullmatch(r"auto|cpu|mps|cuda(:\d+)?", v) is not None,
                       "must be auto, cpu, cuda (or cuda:N) or mps"),
        })

    def steps_per_epoch(self, n_windows: int) -> int:
        return max(1, n_windows // (self.window_stride * self.batch_size))

    def max_epochs(self, n_windows: int) -> int:
        """``epochs``, or as many as pass ``passes`` times over ``n_windows`` but see at most ``windows_seen``."""
        if self.epochs is not None:
            return self.epochs
        seen = min(self.passes * n_windows, self.windows_seen)
        return max(1, round(seen / (self.steps_per_epoch(n_windows) * self.batch_size)))

    def patience_epochs(self, n_windows: int) -> int | None:
        """Epochs without a better validation error after which training stops; None: it never stops early."""
        return max(1, round(self.patience * self.max_epochs(n_windows))) if self.patience > 0 else None


def split_by_time(motion: Motion, seq_len: int, val_fraction: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """Frame ranges ``[a, b)`` of the training and validation parts: the validation part is the end."""
    cut = int(round(motion.n_frames * (1 - val_fraction)))
    if val_fraction > 0:
        cut = min(cut, motion.n_frames - seq_len)
    if cut < seq_len:
        need = seq_len * (2 if val_fraction > 0 else 1)
        raise MotionFileError(motion.source, f"too short to train on: {motion.n_frames} frames are too few for windows of "
                                             f"{seq_len} on both sides of the split; give at least {need} frames "
                                             f"({need / motion.fps:.2f} s)")
    return (0, cut), (cut, motion.n_frames)


def evaluate(model: Model, motion_windows: np.ndarray) -> dict:
    """Metrics of the autoencoded windows: mean position error (cm, every point, relative to the root),
    mean rotation error (degrees, every joint), and the latents' mean and standard deviation per dimension."""
    if len(motion_windows) == 0:
        raise TrainingError(f"no windows of {model.config.seq_len} frames to evaluate")
    z = model.encode(motion_windows)
    out = model.decode(z)
    pos_err = np.linalg.norm(model.positions(out) - model.positions(motion_windows), axis=-1).mean()
    rot_err = np.degrees(quat_angle(out, motion_windows)).mean()
    return {
        "windows": int(len(motion_windows)),
        "position_error_cm": float(pos_err),
        "rotation_error_deg": float(rot_err),
        "latent_mean": [round(float(v), 4) for v in z.mean(0)],
        "latent_std": [round(float(v), 4) for v in z.std(0)],
    }


def duration_in_words(seconds: float) -> str:
    """"about 40 seconds", "about 11 minutes"."""
    return f"about {max(2, round(seconds))} seconds" if seconds < 90 else f"about {round(seconds / 60)} minutes"


def train(
    sources,
    out_dir,
    model_config: ModelConfig | None = None,
    train_config: TrainConfig | None = None,
    resume: bool = False,
    progress: bool = True,
    command: str | None = None,
    on_epoch=None,
    on_plan=None,
) -> Model:
    """Train on motions (paths, bundled names, ``deepmimic:all``, or `Motion`\\s of one skeleton); write ``out_dir``.

    ``out_dir`` gets the weights of the epoch that validated best, the model card and a checkpoint; with
    ``resume`` the run continues from that checkpoint. Training stops at the epoch cap or when the
    validation error has not improved for a ``train_config.patience`` share of them. With ``progress``, the
    expected time is printed first and a bar shows the validation error. ``on_epoch(row)``, if given,
    receives each epoch's losses and validation figures after its checkpoint is written, with the
    training time so far (``wall_s``) and the best epoch (a notebook can plot learning curves live);
    ``on_plan(plan)``, if given, receives the plan before the first epoch: ``max_epochs``, the ``epoch``
    it starts from, ``estimated_s`` for the rest and, when resuming, the ``history`` so far (what a
    panel following another process needs to show the time left). Returns the trained `Model`.

    Examples
    --------
    >>> model = train(["deepmimic:dance_a"], "/tmp/tiny", train_config=TrainConfig(epochs=1), progress=False)  # doctest: +SKIP
    """
    require_torch("training")
    from .fitting import fit

    if isinstance(sources, (str, Path, Motion)):
        sources = [sources]
    motions = [m if isinstance(m, Motion) else load_motion(m) for m in deepmimic.expand_all(sources)]
    if not motions:
        raise TrainingError("train: give at least one motion")
    skeleton = motions[0].skeleton
    for m in motions[1:]:
        check_motion_fits(skeleton, m)
    # the configs as trained: the caller's own are left as they were
    mc = replace(model_config or ModelConfig(), n_joints=skeleton.n_joints)
    tc = replace(train_config or TrainConfig(), sources=[m.source for m in motions])

    ranges, train_x, val_by_source = _training_data(motions, mc, tc)
    val_x = np.concatenate(list(val_by_source.values()))
    model, card = fit(skeleton, mc, tc, train_x, val_x, Path(out_dir), resume, progress, on_epoch, on_plan)
    card.update(data=ranges, command=command or " ".join(sys.argv))
    card["metrics"]["validation_by_source"] = {
        source: {k: v for k, v in evaluate(model, part).items() if k in ("windows", "position_error_cm", "rotation_error_deg")}
        for source, part in val_by_source.items() if len(part)}
    card["engine"] = alignment_for(model, motions)
    save_model(model, out_dir, card)
    return model


def _training_data(motions, mc: ModelConfig, tc: TrainConfig):
    """Every clip split by time into training and validation windows, each also mirrored (``tc.mirror``):
    the frame ranges for the card, the training windows as one tensor, the validation windows by source.
    The validation split holds the end of every clip the model learns from, mirrored copies included, so
    that its latent statistics describe the same distribution the prior was matched on."""
    ranges, train_parts, val_by_source = [], [], {}
    for m in motions:
        (a, b), (c, d) = split_by_time(m, mc.seq_len, tc.val_fraction)
        ranges.append({"source": m.source, "fps": m.fps, "train_frames": [a, b], "validation_frames": [c, d]})
        for v in [m, m.mirrored()] if tc.mirror else [m]:
            train_parts.append(windows(v.rotations[a:b], mc.training_frames))
            val_by_source[v.source] = windows(v.rotations[c:d], mc.seq_len)
    train_x = np.concatenate(train_parts).astype(np.float32)
    if len(train_x) < tc.batch_size:
        seconds = (tc.batch_size / (2 if tc.mirror else 1) + mc.training_frames - 1) / (1 - tc.val_fraction) / motions[0].fps
        raise MotionFileError(", ".join(tc.sources), (
            f"too short to train on: {len(train_x)} training windows of {mc.training_frames} frames, fewer than a batch of "
            f"{tc.batch_size}; give at least {seconds:.1f} s of motion (a longer recording, or several) or a smaller "
            f"batch (--batch-size, TrainConfig.batch_size)"))
    return ranges, train_x, val_by_source


