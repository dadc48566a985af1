"""Training the autoencoder: windows split by time, the two-player loop, early stopping, checkpoints, metrics.

The validation split is the last part of every clip, in time, so that no validation frame is ever seen
in training (random splits of overlapping windows leak). The weights kept are those of the epoch that
validated best. Deterministic for a seed on one machine; resumable from the checkpoint it writes.
"""

from __future__ import annotations

import copy
import math
import platform
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

from . import deepmimic
from .errors import MotionFileError, TrainingError
from .model import AdversarialAutoencoder, ModelConfig, autoencoder_losses, discriminator_loss
from .model_file import CHECKPOINT_NAME, Model, check_motion_fits, save_model
from .motion import Motion, load_motion, windows
from .quat import quat_angle, quat_mul

__all__ = ["TrainConfig", "split_by_time", "train", "evaluate"]


@dataclass
class TrainConfig:
    """How to train; saved in the model card next to the model's own config.

    The defaults are sized for "record in the morning, puppeteer after lunch": five minutes of mocap,
    mirrored, trains in under 15 minutes on a 2-core CPU and validates no worse than 200 full epochs
    did (benchmarks/train_speed.py measures both; models/README.md has the figures). What the model
    learns grows with the number of batches far more than with their size, so the speed comes from
    cheap batches and from not passing over the same frames more often than it helps.
    """

    epochs: int | None = None  # at most this many epochs; None: sized by the data (see `max_epochs`)
    passes: int = 200  # with epochs None: at most this many passes over every training window, as before #15,
    windows_seen: int = 1_600_000  # and at most this many windows in all (about 12.5 minutes on 2 quiet cores)
    patience: float = 0.5  # stop when the validation error has not improved for this share of the epochs (0: never):
    #                        while the learning rate is high a run that went on learning went 54 of 217 epochs
    #                        without a new best, so only a longer stretch means learning has ended
    window_stride: int = 4  # an epoch trains on one window in this many, drawn anew each epoch: consecutive
    #                         windows share 7 of 8 frames, so a quarter of them shows every frame twice
    batch_size: int = 32  # larger batches learned no more per batch and cost more each (benchmarks/train_speed.py)
    lr: float = 2e-3  # on five minutes of mocap in as many batches: 1e-3 validated 3.98 cm, 2e-3 3.77, 3e-3 3.93
    lr_final: float = 2e-5  # the learning rate decays from lr to this over the epochs (cosine)
    lr_discriminator: float = 5e-4  # a stronger discriminator (2e-3) made the game unstable (models/README.md)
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


def _swap_joint(x: torch.Tensor, share: float, generator: torch.Generator) -> torch.Tensor:
    """In a ``share`` of the windows ``(B, L, J, 4)``, give one random joint (not the root) the rotations it
    has in another window of the batch: the model learns to keep a joint's orientation in a body context
    it has not seen with it, which is what joint orientation control asks of it."""
    b, _, j, _ = x.shape
    chosen = torch.rand(b, generator=generator) < share
    joint = torch.randint(1, j, (b,), generator=generator)
    donor = torch.randint(0, b, (b,), generator=generator)
    out = x.clone()
    rows = chosen.nonzero().flatten()
    out[rows, :, joint[rows]] = x[donor[rows], :, joint[rows]]
    return out


def _yaw_turn(x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Turn the root of each window ``(B, L, J, 4)`` about +Y by its own random angle."""
    angle = torch.rand(x.shape[0], generator=generator, dtype=x.dtype) * 2 * math.pi
    turn = torch.zeros(x.shape[0], 1, 4, dtype=x.dtype)
    turn[:, 0, 0], turn[:, 0, 2] = torch.cos(angle / 2), torch.sin(angle / 2)
    out = x.clone()
    out[:, :, 0] = quat_mul(turn, x[:, :, 0])
    return out


@torch.no_grad()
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


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


class _Trainer:
    """The network, its two optimizers and their schedules; one `step` is one batch for both players."""

    def __init__(self, net: AdversarialAutoencoder, tc: TrainConfig, max_epochs: int, skeleton, device):
        self.net, self.tc, self.device, self.parents = net, tc, device, skeleton.parents
        self.offsets = torch.as_tensor(skeleton.offsets, dtype=torch.float32, device=device)
        autoencoder_params = [p for n, p in net.named_parameters() if not n.startswith("discriminator")]
        # fused: one kernel for all parameters instead of several per tensor (a third of the time on CPU)
        self.opt = torch.optim.Adam(autoencoder_params, lr=tc.lr, fused=True)
        self.opt_d = torch.optim.Adam(net.discriminator.parameters(), lr=tc.lr_discriminator, fused=True)
        floor = tc.lr_final / tc.lr

        def cosine(e):  # both players slow down together, so that neither overpowers the other late on
            return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * min(e / max(max_epochs, 1), 1.0)))

        self.schedule = torch.optim.lr_scheduler.LambdaLR(self.opt, cosine)
        self.schedule_d = torch.optim.lr_scheduler.LambdaLR(self.opt_d, cosine)

    def step(self, x: torch.Tensor, generator: torch.Generator) -> dict:
        """Train both players on the windows ``x``; returns the losses (detached tensors)."""
        tc = self.tc
        if tc.yaw_augment:
            x = _yaw_turn(x, generator)
        if tc.joint_swap > 0:
            x = _swap_joint(x, tc.joint_swap, generator)
        x = x.to(self.device)
        loss, parts, z = autoencoder_losses(self.net, x, self.offsets, self.parents)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        for _ in range(tc.discriminator_steps):
            d_loss = discriminator_loss(self.net, z, generator)
            self.opt_d.zero_grad()
            d_loss.backward()
            self.opt_d.step()
        return {**parts, "discriminator": d_loss.detach()}

    def state(self) -> dict:
        return {"model": self.net.state_dict(), "optimizer": self.opt.state_dict(),
                "optimizer_discriminator": self.opt_d.state_dict(), "schedule": self.schedule.state_dict(),
                "schedule_discriminator": self.schedule_d.state_dict()}

    def load(self, state: dict) -> None:
        self.net.load_state_dict(state["model"])
        self.opt.load_state_dict(state["optimizer"])
        self.opt_d.load_state_dict(state["optimizer_discriminator"])
        self.schedule.load_state_dict(state["schedule"])
        self.schedule_d.load_state_dict(state["schedule_discriminator"])


def _seconds_per_epoch(trainer: _Trainer, skeleton, train_x, val_x, steps: int) -> float:
    """Time batches (half a second of them) and a validation on a copy of the network: what an epoch will take."""
    probe = _Trainer(copy.deepcopy(trainer.net), trainer.tc, 1, skeleton, trainer.device)
    generator = torch.Generator().manual_seed(0)
    x = train_x[: trainer.tc.batch_size]
    probe.step(x, generator)  # the first batch sets up kernels and optimizer state
    began, n = time.perf_counter(), 0
    while n < 3 or time.perf_counter() - began < 0.5:
        probe.step(x, generator)
        n += 1
    per_step = (time.perf_counter() - began) / n
    began = time.perf_counter()
    if len(val_x):
        evaluate(Model(probe.net, skeleton), val_x)
    return steps * per_step + time.perf_counter() - began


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
    threads = torch.get_num_threads()
    torch.set_num_threads(tc.threads)
    try:
        model, card = _fit(skeleton, mc, tc, train_x, val_x, Path(out_dir), resume, progress, on_epoch, on_plan)
    finally:
        torch.set_num_threads(threads)
    card.update(data=ranges, command=command or " ".join(sys.argv))
    card["metrics"]["validation_by_source"] = {
        source: {k: v for k, v in evaluate(model, part).items() if k in ("windows", "position_error_cm", "rotation_error_deg")}
        for source, part in val_by_source.items() if len(part)}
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
            train_parts.append(windows(v.rotations[a:b], mc.seq_len))
            val_by_source[v.source] = windows(v.rotations[c:d], mc.seq_len)
    train_x = torch.from_numpy(np.concatenate(train_parts)).float()
    if len(train_x) < tc.batch_size:
        seconds = (tc.batch_size / (2 if tc.mirror else 1) + mc.seq_len - 1) / (1 - tc.val_fraction) / motions[0].fps
        raise MotionFileError(", ".join(tc.sources), (
            f"too short to train on: {len(train_x)} training windows of {mc.seq_len} frames, fewer than a batch of "
            f"{tc.batch_size}; give at least {seconds:.1f} s of motion (a longer recording, or several) or a smaller "
            f"batch (--batch-size, TrainConfig.batch_size)"))
    return ranges, train_x, val_by_source


def _epoch(trainer: _Trainer, train_x, steps: int, generator) -> dict:
    """One epoch: ``steps`` batches of windows drawn anew, the learning rates' schedule stepped; the
    mean of each loss over the batches."""
    batch = trainer.tc.batch_size
    trainer.net.train()
    order = torch.randperm(len(train_x), generator=generator)
    sums = {}
    for k in range(steps):
        for key, value in trainer.step(train_x[order[k * batch : (k + 1) * batch]], generator).items():
            sums[key] = sums.get(key, 0.0) + value
    trainer.schedule.step()
    trainer.schedule_d.step()
    trainer.net.eval()
    return {k: float(v) / steps for k, v in sums.items()}


def _save_checkpoint(path: Path, trainer: _Trainer, generator, history, epoch: int, wall: float, best: dict) -> None:
    """Everything a resumed run needs, written aside and then renamed: a kill never leaves half a file."""
    torch.save({**trainer.state(), "generator": generator.get_state(), "torch_rng": torch.get_rng_state(),
                "history": history, "epoch": epoch, "wall_s": wall, "best": best}, path.with_suffix(".tmp"))
    path.with_suffix(".tmp").replace(path)


def _card(model, mc: ModelConfig, tc: TrainConfig, train_x, val_x, steps, max_epochs, history, best, estimate, wall, device) -> dict:
    """The model card of a finished training: its settings, data sizes, epochs, times and validation."""
    return {
        "skeleton": None,  # filled in by save_model
        "model_config": asdict(mc),
        "train_config": asdict(tc),
        "training_windows": int(len(train_x)),
        "windows_per_epoch": steps * tc.batch_size,
        "validation_windows": int(len(val_x)),
        "seed": tc.seed,
        "epochs": len(history),
        "max_epochs": max_epochs,
        "best_epoch": best["epoch"],
        "stopped_early": len(history) < max_epochs,
        "estimated_time_s": round(estimate, 1),
        "wall_time_s": round(wall, 1),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, torch {torch.__version__}, {torch.get_num_threads()} threads, {device.type}",
        "metrics": {"validation": evaluate(model, val_x) if len(val_x) else None},
        "history": history,
    }


def _fit(skeleton, mc: ModelConfig, tc: TrainConfig, train_x, val_x, out: Path, resume, progress, on_epoch, on_plan):
    """The training loop: epochs of random windows, validation, the best epoch kept, checkpoints."""
    from tqdm.auto import tqdm

    max_epochs, patience = tc.max_epochs(len(train_x)), tc.patience_epochs(len(train_x))
    steps = tc.steps_per_epoch(len(train_x))
    torch.manual_seed(tc.seed)
    generator = torch.Generator().manual_seed(tc.seed)
    device = _device(tc.device)
    net = AdversarialAutoencoder(mc).to(device)
    model = Model(net, skeleton)
    trainer = _Trainer(net, tc, max_epochs, skeleton, device)
    val_check = val_x[:: tc.window_stride]  # validation windows overlap as training windows do
    history, epoch, wall = [], 0, 0.0
    best = {"epoch": 0, "val_position_cm": math.inf, "model": None}

    out.mkdir(parents=True, exist_ok=True)
    checkpoint = out / CHECKPOINT_NAME
    if resume:
        if not checkpoint.is_file():
            raise TrainingError(f"{checkpoint}: no checkpoint to resume from")
        state = torch.load(checkpoint, map_location="cpu", weights_only=True)
        trainer.load(state)
        generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        history, epoch, wall = state["history"], state["epoch"], state["wall_s"]
        best = state.get("best") or {**best, "epoch": epoch, "model": state["model"]}  # a checkpoint of before #15

    def done(e):
        return e >= max_epochs or (patience is not None and len(val_x) > 0 and e - best["epoch"] >= patience)

    estimate = 0.0 if done(epoch) else (max_epochs - epoch) * _seconds_per_epoch(trainer, skeleton, train_x, val_check, steps)
    if progress and not done(epoch):
        stop = f", sooner if the validation error stops improving for {patience} epoch{'s' * (patience > 1)}" if patience and len(val_x) else ""
        print(f"training on {len(train_x)} windows, {steps * tc.batch_size} an epoch, validated on one window in "
              f"{tc.window_stride} after each: at most {max_epochs} epochs{stop}, {duration_in_words(estimate)}", flush=True)
    if on_plan is not None:
        on_plan({"max_epochs": max_epochs, "epoch": epoch, "estimated_s": round(estimate, 1), "history": history})
    bar = tqdm(desc="training", disable=not progress, initial=epoch, total=max_epochs, unit="epoch")
    while not done(epoch):
        began = time.perf_counter()
        losses = _epoch(trainer, train_x, steps, generator)
        epoch += 1
        row = {"epoch": epoch, **losses}
        if len(val_check):
            metrics = evaluate(model, val_check)
            row["val_position_cm"], row["val_rotation_deg"] = metrics["position_error_cm"], metrics["rotation_error_deg"]
        if row.get("val_position_cm", -math.inf) < best["val_position_cm"] or not len(val_check):
            best = {"epoch": epoch, "val_position_cm": row.get("val_position_cm", math.nan),
                    "model": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()}}
        history.append({k: round(v, 5) if isinstance(v, float) else v for k, v in row.items()})
        wall += time.perf_counter() - began
        bar.update(1)
        bar.set_postfix_str(f"validation {row.get('val_position_cm', math.nan):.2f} cm (best {best['val_position_cm']:.2f}"
                            f" at epoch {best['epoch']}), rotation loss {row['rotation']:.4f}")
        if epoch % tc.checkpoint_every == 0 or done(epoch):
            _save_checkpoint(checkpoint, trainer, generator, history, epoch, wall, best)
        if on_epoch is not None:
            on_epoch({**history[-1], "wall_s": round(wall, 3), "best_epoch": best["epoch"]})
    bar.close()
    net.load_state_dict(best["model"])
    net.cpu().eval()
    card = _card(model, mc, tc, train_x, val_x, steps, max_epochs, history, best, estimate, wall, device)
    return model, card
