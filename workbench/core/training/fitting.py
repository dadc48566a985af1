"""The training loop in torch: the two players and their optimizers, augmentation, epochs of random
windows, early stopping, the best epoch kept, checkpoints (`workbench.core.training.train` calls it).
"""

from __future__ import annotations

import copy
import math
import platform
import time
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

from ..errors import TrainingError
from ..fk import forward_kinematics
from ..model.codec import ModelConfig
from ..model.network import AdversarialAutoencoder, autoencoder_losses, discriminator_loss, weights_of
from ..model.trained import CHECKPOINT_NAME, Model
from ..quat import quat_mul
from .config import TrainConfig, duration_in_words
from .validation import evaluate, reconstruction_errors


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


def _device(name: str) -> torch.device:
    """``auto``: a CUDA card, else Apple's GPU (MPS), else the CPU."""
    if name != "auto":
        return torch.device(name)
    if torch.cuda.is_available():
        return torch.device("cuda")
    return torch.device("mps" if torch.backends.mps.is_available() else "cpu")


class _Trainer:
    """The network, its two optimizers and their schedules; one `step` is one batch for both players."""

    def __init__(self, net: AdversarialAutoencoder, tc: TrainConfig, max_epochs: int, skeleton, device):
        self.net, self.tc, self.device, self.parents, self.max_epochs = net, tc, device, skeleton.parents, max_epochs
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
        loss, parts, z = autoencoder_losses(self.net, x, self.offsets, self.parents, self.forcing, generator)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        for _ in range(tc.discriminator_steps):
            d_loss = discriminator_loss(self.net, z, generator)
            self.opt_d.zero_grad()
            d_loss.backward()
            self.opt_d.step()
        return {**parts, "discriminator": d_loss.detach()}

    def validation_errors(self, windows: torch.Tensor) -> tuple[float, float]:
        """`reconstruction_errors` of the network as it is now on ``windows``, in torch: what `evaluate` gives
        the model as it will play, to float32's rounding, in less time (an epoch of five minutes of mocap: 2.31
        against 2.77 s; models/README.md, *Batches of 128 over a million windows*)."""
        with torch.no_grad():
            x = windows.to(self.device, torch.float32)
            return reconstruction_errors(self.net(x), x, lambda q: forward_kinematics(q, self.offsets, self.parents))

    @property
    def forcing(self) -> float:
        """How often an autoregressive decoder is fed the recording's previous frame now: from always at the
        start down to never at ``teacher_forcing`` of the epochs (linearly), its own outputs after that."""
        span = self.tc.teacher_forcing * self.max_epochs
        return max(0.0, 1.0 - self.schedule.last_epoch / span) if span > 0 else 0.0

    def state(self) -> dict:
        return {
            "model": self.net.state_dict(),
            "optimizer": self.opt.state_dict(),
            "optimizer_discriminator": self.opt_d.state_dict(),
            "schedule": self.schedule.state_dict(),
            "schedule_discriminator": self.schedule_d.state_dict(),
        }

    def load(self, state: dict) -> None:
        self.net.load_state_dict(state["model"])
        self.opt.load_state_dict(state["optimizer"])
        self.opt_d.load_state_dict(state["optimizer_discriminator"])
        self.schedule.load_state_dict(state["schedule"])
        self.schedule_d.load_state_dict(state["schedule_discriminator"])


def _seconds_per_epoch(trainer: _Trainer, skeleton, train_x, val_x, steps: int) -> float:
    """Time batches (half a second of them) and a validation on a copy of the network: what an epoch will take.

    Each is timed after a first call: the first batch sets up kernels and optimizer state, and a first
    call's one-time cost counted in every epoch made the plan of a first training seven times too long
    (models/README.md, *The plan*)."""
    probe = _Trainer(copy.deepcopy(trainer.net), trainer.tc, 1, skeleton, trainer.device)
    generator = torch.Generator().manual_seed(0)
    x = train_x[: trainer.tc.batch(len(train_x))]
    probe.step(x, generator)
    began, n = time.perf_counter(), 0
    while n < 3 or time.perf_counter() - began < 0.5:
        probe.step(x, generator)
        n += 1
    per_step = (time.perf_counter() - began) / n
    if not len(val_x):
        return steps * per_step
    probe.validation_errors(val_x[:1])
    began = time.perf_counter()
    probe.validation_errors(val_x)
    return steps * per_step + time.perf_counter() - began


def _played(net: AdversarialAutoencoder, skeleton) -> Model:
    """The network's weights as they are now, as a `Model` plays them (validation measures what will play)."""
    return Model(net.config, weights_of(net), skeleton)


def _epoch(trainer: _Trainer, train_x, steps: int, generator) -> dict:
    """One epoch: ``steps`` batches of windows drawn anew, the learning rates' schedule stepped; the
    mean of each loss over the batches."""
    batch = trainer.tc.batch(len(train_x))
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
    torch.save(
        {
            **trainer.state(),
            "generator": generator.get_state(),
            "torch_rng": torch.get_rng_state(),
            "history": history,
            "epoch": epoch,
            "wall_s": wall,
            "best": best,
        },
        path.with_suffix(".tmp"),
    )
    path.with_suffix(".tmp").replace(path)


def _card(model, mc: ModelConfig, tc: TrainConfig, train_x, val_x, max_epochs, history, best, estimate, wall, device) -> dict:
    """The model card of a finished training: its settings, data sizes, epochs, times and validation."""
    return {
        "skeleton": None,  # filled in by save_model
        "model_config": asdict(mc),
        "train_config": asdict(tc),
        "training_windows": int(len(train_x)),
        "batch": tc.batch(len(train_x)),
        "windows_per_epoch": tc.windows_per_epoch(len(train_x)),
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


def fit(
    skeleton,
    mc: ModelConfig,
    tc: TrainConfig,
    train_x: np.ndarray,
    val_x: np.ndarray,
    out: Path,
    resume,
    progress,
    on_epoch,
    on_plan,
    after=None,
) -> tuple[Model, dict]:
    """Train on ``train_x`` with ``tc.threads`` torch threads; the model of the best epoch and its card.
    ``after(model)``: the seconds the work after the epochs will take (the alignment's measure), asked of
    the untrained network as it plays, for the plan.

    Subnormal floats (below 1.2e-38) count as zero meanwhile: in stretches of a training they appear in
    the arithmetic, and the CPU's slow path for them made batches up to three times slower
    (models/README.md); as zero they change no figure that matters.
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(tc.threads)
    flushing = torch.set_flush_denormal(True)
    try:
        return _fit(skeleton, mc, tc, torch.from_numpy(train_x), val_x, out, resume, progress, on_epoch, on_plan, after)
    finally:
        torch.set_num_threads(threads)
        if flushing:
            torch.set_flush_denormal(False)


def _say_plan(tc: TrainConfig, windows: int, max_epochs: int, patience, estimate: float, after_s: float, progress) -> None:
    """The plan in one line before the first epoch: the windows, the epochs at most, the time with the measure after."""
    if not progress:
        return
    stop = f", sooner if the validation error stops improving for {patience} epoch{'s' * (patience > 1)}" if patience else ""
    measure = f" ({duration_in_words(after_s)} of it measuring the body under controls after)" if after_s else ""
    print(
        f"training on {windows} windows, {tc.windows_per_epoch(windows)} an epoch in batches of {tc.batch(windows)}, "
        f"validated on one window in {tc.window_stride} after each: at most {max_epochs} epochs{stop}, "
        f"{duration_in_words(estimate + after_s)}{measure}",
        flush=True,
    )


def _fit(skeleton, mc: ModelConfig, tc: TrainConfig, train_x, val_x, out: Path, resume, progress, on_epoch, on_plan, after):
    """The training loop: epochs of random windows, validation, the best epoch kept, checkpoints."""
    from tqdm.auto import tqdm

    max_epochs, patience = tc.max_epochs(len(train_x)), tc.patience_epochs(len(train_x))
    steps = tc.steps_per_epoch(len(train_x))
    torch.manual_seed(tc.seed)
    generator = torch.Generator().manual_seed(tc.seed)
    device = _device(tc.device)
    net = AdversarialAutoencoder(mc).to(device)
    trainer = _Trainer(net, tc, max_epochs, skeleton, device)
    val_check = torch.from_numpy(val_x[:: tc.window_stride])  # validation windows overlap as training windows do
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
    planned = progress or on_plan is not None  # the measure's estimate takes seconds: only for a plan that is read
    after_s = after(_played(net, skeleton)) if after is not None and planned and not done(epoch) else 0.0
    if not done(epoch):
        _say_plan(tc, len(train_x), max_epochs, patience if len(val_x) else None, estimate, after_s, progress)
    if on_plan is not None:
        plan = {
            "max_epochs": max_epochs,
            "epoch": epoch,
            "estimated_s": round(estimate + after_s, 1),
            "after_s": round(after_s, 1),
        }
        on_plan({**plan, "history": history})
    bar = tqdm(desc="training", disable=not progress, initial=epoch, total=max_epochs, unit="epoch")
    while not done(epoch):
        began = time.perf_counter()
        losses = _epoch(trainer, train_x, steps, generator)
        epoch += 1
        row = {"epoch": epoch, **losses}
        if len(val_check):
            row["val_position_cm"], row["val_rotation_deg"] = trainer.validation_errors(val_check)
        if row.get("val_position_cm", -math.inf) < best["val_position_cm"] or not len(val_check):
            best = {
                "epoch": epoch,
                "val_position_cm": row.get("val_position_cm", math.nan),
                "model": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
            }
        history.append({k: round(v, 5) if isinstance(v, float) else v for k, v in row.items()})
        wall += time.perf_counter() - began
        bar.update(1)
        bar.set_postfix_str(
            f"validation {row.get('val_position_cm', math.nan):.2f} cm (best {best['val_position_cm']:.2f}"
            f" at epoch {best['epoch']}), rotation loss {row['rotation']:.4f}"
        )
        if epoch % tc.checkpoint_every == 0 or done(epoch):
            _save_checkpoint(checkpoint, trainer, generator, history, epoch, wall, best)
        if on_epoch is not None:
            on_epoch({**history[-1], "wall_s": round(wall, 3), "best_epoch": best["epoch"]})
    bar.close()
    net.load_state_dict(best["model"])
    model = _played(net.cpu().eval(), skeleton)
    card = _card(model, mc, tc, train_x, val_x, max_epochs, history, best, estimate, wall, device)
    return model, card
