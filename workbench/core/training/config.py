"""How to train (`TrainConfig`) and how long that takes, in words: torch-free, so that the command line,
the panel and the torch loop (`fitting`) all read the same settings."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..errors import ConfigError, number, setting, whole

__all__ = ["TrainConfig", "duration_in_words"]

#: a training sized by the data takes batches smaller than ``batch_size`` (down to `TrainConfig.least_batch`) where
#: it would take fewer than this many of them: what a model learns grows with its batches more than with their
#: size (models/README.md, *Batches of 128 over a million windows*: the bundled dance clips validated 8.6-9.0 cm in
#: batches of 32 and 9.8-10.9 cm in the 500 batches of 128 they would have made)
LEAST_BATCHES = 7_500


@dataclass
class TrainConfig:
    """How to train; saved in the model card next to the model's own config.

    The defaults are sized for "your dancer before the coffee is cold": five minutes of mocap, mirrored,
    train in batches of 128 over a million windows: 6.9 minutes on a 2-core laptop, against 20.5 for the 1.6
    million windows in batches of 32 of before #40, validating within their spread (benchmarks/train_speed.py
    measures it; models/README.md has the figures for each default).

    Parameters
    ----------
    epochs : int or None
        At most this many epochs; None sizes them by the data (`max_epochs`).
    passes, windows_seen : int
        With ``epochs`` None: at most this many passes over every training window, and this many windows
        in all.
    patience : float
        Stop when the validation error has not improved for this share of the epochs (0: never).
    window_stride : int
        An epoch trains on one window in this many, drawn anew each epoch.
    batch_size : int
        Windows a batch at most: fewer where a training sized by the data would take fewer than
        `LEAST_BATCHES` batches (but at least 32), all the training windows where there are fewer.
    lr, lr_final, lr_discriminator : float
        The autoencoder's learning rate, decaying to ``lr_final`` by a cosine; the discriminator's.
    discriminator_steps : int
        Discriminator updates per autoencoder update.
    val_fraction : float
        The end of every clip held out for validation, this share of its frames.
    mirror, yaw_augment : bool
        Add every clip mirrored left/right; turn each window about the vertical by a random angle.
    joint_swap : float
        Share of windows in which one joint's rotations come from another window.
    teacher_forcing : float
        For an autoregressive decoder (`ModelConfig.decoder`): the share of the epochs over which the pose fed
        back goes from the recording's (teacher forcing) to the decoder's own.
    seed : int
        Of the initialisation, the windows drawn and the augmentations.
    checkpoint_every : int
        Epochs between checkpoints (a stopped run resumes from the last).
    threads : int
        Torch threads.
    device : str
        ``"cpu"``, ``"cuda"`` (or ``"cuda:N"``), ``"mps"`` or ``"auto"`` (CUDA, else Apple's MPS, where present).
    measure_alignment : bool
        After training, measure whether the body trembles under controls and write the alignment share that
        steadies it in the card (`performance.perform.alignment_for`); off (a quick test run), the card names
        none.
    sources : list of str
        What was trained on: filled in by `train`.
    """

    epochs: int | None = setting(None, "at most this many epochs; None: sized by the data (--passes, --windows-seen)")
    passes: int = setting(200, "with no --epochs: at most this many passes over every training window")
    windows_seen: int = setting(
        1_000_000,
        "with no --epochs: at most this many windows in all (models/README.md: the time it takes for five minutes of motion)",
    )
    patience: float = setting(
        0.5,
        "stop when the validation error has not improved for this share of the epochs (0: "
        "never); a run still learning can go a quarter of its epochs without a new best",
    )
    window_stride: int = setting(
        4, "an epoch trains on one window in this many, drawn anew each epoch (consecutive windows share all frames but one)"
    )
    batch_size: int = setting(
        128,
        "windows a batch at most: larger ones cost less a window; a training sized by the data that would take "
        f"fewer than {LEAST_BATCHES} batches takes smaller ones, down to 32 (models/README.md)",
    )
    lr: float = setting(3e-3, "the autoencoder's learning rate, at the start (models/README.md: the rates tried)")
    lr_final: float = setting(2e-5, "the learning rate decays from --lr to this over the epochs (cosine)")
    lr_discriminator: float = setting(
        5e-4, "the discriminator's learning rate: higher made the game unstable, except with --w-penalty"
    )
    discriminator_steps: int = setting(1, "discriminator updates per autoencoder update")
    val_fraction: float = setting(0.15, "the end of every clip held out for validation, this share of its frames")
    mirror: bool = setting(True, "add every clip mirrored left/right")
    yaw_augment: bool = setting(False, "turn each training window about the vertical by a random angle")
    joint_swap: float = setting(0.5, "share of windows in which one joint's rotations come from another window")
    teacher_forcing: float = setting(
        0.5,
        "for an autoregressive decoder: the share of the epochs over which the pose fed back goes from the "
        "recording's to the decoder's own (linearly); its own after that",
    )
    seed: int = setting(0, "of the weights' initialisation, the windows drawn and the augmentations")
    checkpoint_every: int = setting(10, "epochs between checkpoints (a stopped run resumes from the last)")
    threads: int = setting(1, "torch threads: a batch's tensors are too small to share out, and the other cores stay free")
    device: str = setting("auto", "cpu, cuda (or cuda:N), mps, or auto (CUDA, else Apple's MPS, where present)")
    measure_alignment: bool = setting(
        True,
        "after training, play the model under controls and write in its card the "
        "alignment share that steadies it (two minutes for five minutes of mocap on two cores); off: it plays unaligned",
    )
    sources: list[str] = field(default_factory=list)

    def __post_init__(self):
        ConfigError.check(
            self,
            {
                "epochs": (
                    lambda v: v is None or whole(1)[0](v),
                    "must be None (sized by the data) or a whole number of at least 1",
                ),
                **{
                    name: whole(1)
                    for name in ("passes", "windows_seen", "window_stride", "batch_size", "checkpoint_every", "threads")
                },
                "discriminator_steps": whole(0),
                "patience": number(0.0),
                **{name: number(0.0, above=True) for name in ("lr", "lr_final", "lr_discriminator")},
                "val_fraction": number(0.0, most=0.9),
                "joint_swap": number(0.0, most=1.0),
                "teacher_forcing": number(0.0, most=1.0),
                "device": (
                    lambda v: isinstance(v, str) and re.fullmatch(r"auto|cpu|mps|cuda(:\d+)?", v) is not None,
                    "must be auto, cpu, cuda (or cuda:N) or mps",
                ),
            },
        )

    @property
    def least_batch(self) -> int:
        """The fewest training windows a training takes: a batch, or 32 where batches are larger (a shorter
        recording trains in batches of all its windows)."""
        return min(self.batch_size, 32)

    def batch(self, n_windows: int) -> int:
        """Windows a batch out of ``n_windows``: ``batch_size``, smaller where a training sized by the data would
        take fewer than `LEAST_BATCHES` of them (down to `least_batch`), all of them where there are fewer."""
        size = self.batch_size
        if self.epochs is None:
            size = min(size, max(self.least_batch, self.seen(n_windows) // LEAST_BATCHES))
        return min(size, n_windows)

    def seen(self, n_windows: int) -> int:
        """The windows a training sized by the data sees: ``passes`` over ``n_windows``, at most ``windows_seen``."""
        return min(self.passes * n_windows, self.windows_seen)

    def steps_per_epoch(self, n_windows: int) -> int:
        return max(1, n_windows // (self.window_stride * self.batch(n_windows)))

    def windows_per_epoch(self, n_windows: int) -> int:
        return self.steps_per_epoch(n_windows) * self.batch(n_windows)

    def max_epochs(self, n_windows: int) -> int:
        """``epochs``, or as many as pass ``passes`` times over ``n_windows`` but see at most ``windows_seen``."""
        if self.epochs is not None:
            return self.epochs
        return max(1, round(self.seen(n_windows) / self.windows_per_epoch(n_windows)))

    def patience_epochs(self, n_windows: int) -> int | None:
        """Epochs without a better validation error after which training stops; None: it never stops early."""
        return max(1, round(self.patience * self.max_epochs(n_windows))) if self.patience > 0 else None


def duration_in_words(seconds: float) -> str:
    """ "about 40 seconds", "about 11 minutes"."""
    return f"about {max(2, round(seconds))} seconds" if seconds < 90 else f"about {round(seconds / 60)} minutes"
