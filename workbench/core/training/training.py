"""Training the autoencoder: the motions read, split by time and mirrored, fitted, measured and saved.
The torch loop itself (the two players, early stopping, checkpoints) is `fitting`, imported only to train.

The weights kept are those of the epoch that validated best. Deterministic for a seed on one machine;
resumable from the checkpoint it writes.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import MotionFileError, TrainingError, require_torch
from ..model.codec import ModelConfig
from ..model.trained import Model, check_motion_fits, save_model
from ..motion import deepmimic
from ..motion.motion import Motion, load_motion, windows
from ..performance.perform import alignment_cost_s, alignment_for
from .config import TrainConfig
from .validation import evaluate, split_by_time

__all__ = ["train"]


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
    """Train the autoencoder on motions of one skeleton and write it, with its card, to ``out_dir``.

    Training stops at the epoch cap or when the validation error has not improved for a
    ``train_config.patience`` share of the epochs; the weights kept are the best epoch's.

    Parameters
    ----------
    sources : str, path, Motion or a list of them
        Files, bundled names, ``deepmimic:all`` or `Motion`\\s, all of one skeleton.
    out_dir : str or path
        Gets the weights of the epoch that validated best, the model card and a checkpoint.
    model_config, train_config : ModelConfig, TrainConfig or None
        The model's shape and losses, and how to train; None: the defaults. The caller's are left as they
        were: ``n_joints`` is taken from the motion, ``sources`` filled in, in copies.
    resume : bool
        Continue from the checkpoint in ``out_dir``.
    progress : bool
        Print the expected time first, then a bar that shows the validation error.
    command : str or None
        The command line the card records; None: this process's own.
    on_epoch : callable or None
        ``on_epoch(row)`` gets each epoch's losses and validation figures after its checkpoint is written,
        with the training time so far (``wall_s``) and the best epoch: a notebook can plot learning
        curves live.
    on_plan : callable or None
        ``on_plan(plan)`` gets the plan before the first epoch: ``max_epochs``, the ``epoch`` it starts
        from, ``estimated_s`` for the rest (``after_s`` of it the alignment's measure after the epochs)
        and, when resuming, the ``history`` so far: what a panel following another process needs to
        show the time left.

    Returns
    -------
    Model
        The trained model, as saved in ``out_dir``.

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
    after = (lambda played: alignment_cost_s(played, motions)) if tc.measure_alignment else None
    model, card = fit(skeleton, mc, tc, train_x, val_x, Path(out_dir), resume, progress, on_epoch, on_plan, after)
    card.update(data=ranges, command=command or " ".join(sys.argv))
    card["metrics"]["validation_by_source"] = {
        source: {k: v for k, v in evaluate(model, part).items() if k in ("windows", "position_error_cm", "rotation_error_deg")}
        for source, part in val_by_source.items()
        if len(part)
    }
    if tc.measure_alignment:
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
    least = tc.least_batch
    if len(train_x) < least:
        seconds = (least / (2 if tc.mirror else 1) + mc.training_frames - 1) / (1 - tc.val_fraction) / motions[0].fps
        raise MotionFileError(
            ", ".join(tc.sources),
            (
                f"too short to train on: {len(train_x)} training windows of {mc.training_frames} frames, fewer than a batch of "
                f"{least}; give at least {seconds:.1f} s of motion (a longer recording, or several) or a smaller "
                f"batch (--batch-size, TrainConfig.batch_size)"
            ),
        )
    return ranges, train_x, val_by_source
