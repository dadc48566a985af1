"""Training the autoencoder: windows split by time, the two-player loop, checkpoints, metrics.

The validation split is the last part of every clip, in time, so that no validation frame is ever seen
in training (random splits of overlapping windows leak). Deterministic for a seed on one machine;
resumable from the checkpoint it writes.
"""

from __future__ import annotations

import math
import platform
import sys
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

from . import deepmimic
from .errors import WorkbenchError
from .model import AdversarialAutoencoder, ModelConfig, autoencoder_losses, discriminator_loss
from .model_file import CHECKPOINT_NAME, Model, check_motion_fits, save_model
from .motion import Motion, load_motion, windows
from .quat import quat_angle, quat_mul

__all__ = ["TrainConfig", "split_by_time", "train", "evaluate"]


@dataclass
class TrainConfig:
    """How to train; saved in the model card next to the model's own config."""

    epochs: int = 200
    batch_size: int = 32
    lr: float = 1e-3
    lr_final: float = 2e-5  # the learning rate decays from lr to this over the epochs (cosine)
    lr_discriminator: float = 5e-4
    discriminator_steps: int = 1  # discriminator updates per autoencoder update
    val_fraction: float = 0.15
    mirror: bool = True  # add every clip mirrored left/right
    yaw_augment: bool = False  # turn each training window about the vertical by a random angle
    joint_swap: float = 0.5  # share of windows in which one joint's rotations come from another window
    seed: int = 0
    checkpoint_every: int = 10
    device: str = "auto"  # "cpu", "cuda" or "auto" (CUDA when present)
    sources: list[str] = field(default_factory=list)


def split_by_time(motion: Motion, seq_len: int, val_fraction: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """Frame ranges ``[a, b)`` of the training and validation parts: the validation part is the end."""
    cut = int(round(motion.n_frames * (1 - val_fraction)))
    if val_fraction > 0:
        cut = min(cut, motion.n_frames - seq_len)
    if cut < seq_len:
        raise WorkbenchError(f"{motion.source}: {motion.n_frames} frames are too few for windows of {seq_len} on both sides of the split")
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
        raise WorkbenchError(f"no windows of {model.config.seq_len} frames to evaluate")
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


def train(
    sources,
    out_dir,
    model_config: ModelConfig | None = None,
    train_config: TrainConfig | None = None,
    resume: bool = False,
    progress: bool = True,
    command: str | None = None,
    on_epoch=None,
) -> Model:
    """Train on motions (paths, bundled names, ``deepmimic:all``, or `Motion`\\s of one skeleton); write ``out_dir``.

    ``out_dir`` gets the weights, the model card and a checkpoint; with ``resume`` the run continues from
    that checkpoint up to ``train_config.epochs``. ``on_epoch(row)``, if given, receives each epoch's
    losses and validation figures after its checkpoint is written (a notebook can plot learning
    curves live). Returns the trained `Model`.

    Examples
    --------
    >>> model = train(["deepmimic:dance_a"], "/tmp/tiny", train_config=TrainConfig(epochs=1), progress=False)  # doctest: +SKIP
    """
    from tqdm.auto import tqdm

    tc = train_config or TrainConfig()
    if isinstance(sources, (str, Path, Motion)):
        sources = [sources]
    motions = [m if isinstance(m, Motion) else load_motion(m) for m in deepmimic.expand_all(sources)]
    if not motions:
        raise WorkbenchError("train: give at least one motion")
    skeleton = motions[0].skeleton
    for m in motions[1:]:
        check_motion_fits(skeleton, m)
    mc = model_config or ModelConfig()
    mc.n_joints = skeleton.n_joints
    tc.sources = [m.source for m in motions]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    # the validation split holds the end of every clip the model learns from, mirrored copies included,
    # so that its latent statistics describe the same distribution the prior was matched on
    ranges, train_parts, val_by_source = [], [], {}
    for m in motions:
        (a, b), (c, d) = split_by_time(m, mc.seq_len, tc.val_fraction)
        ranges.append({"source": m.source, "fps": m.fps, "train_frames": [a, b], "validation_frames": [c, d]})
        for v in [m, m.mirrored()] if tc.mirror else [m]:
            train_parts.append(windows(v.rotations[a:b], mc.seq_len))
            val_by_source[v.source] = windows(v.rotations[c:d], mc.seq_len)
    train_x = torch.from_numpy(np.concatenate(train_parts)).float()
    val_x = np.concatenate(list(val_by_source.values()))

    torch.manual_seed(tc.seed)
    generator = torch.Generator().manual_seed(tc.seed)
    device = _device(tc.device)
    net = AdversarialAutoencoder(mc)
    model = Model(net, skeleton)
    offsets = torch.as_tensor(skeleton.offsets, dtype=torch.float32, device=device)
    parents = skeleton.parents
    autoencoder_params = [p for n, p in net.named_parameters() if not n.startswith("discriminator")]
    opt = torch.optim.Adam(autoencoder_params, lr=tc.lr)
    opt_d = torch.optim.Adam(net.discriminator.parameters(), lr=tc.lr_discriminator)
    floor = tc.lr_final / tc.lr

    def cosine(e):  # both players slow down together, so that neither overpowers the other late on
        return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * min(e / max(tc.epochs, 1), 1.0)))

    schedule = torch.optim.lr_scheduler.LambdaLR(opt, cosine)
    schedule_d = torch.optim.lr_scheduler.LambdaLR(opt_d, cosine)
    history, start_epoch, wall = [], 0, 0.0

    checkpoint = out / CHECKPOINT_NAME
    if resume:
        if not checkpoint.is_file():
            raise WorkbenchError(f"{checkpoint}: no checkpoint to resume from")
        state = torch.load(checkpoint, weights_only=True)
        net.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        opt_d.load_state_dict(state["optimizer_discriminator"])
        schedule.load_state_dict(state["schedule"])
        schedule_d.load_state_dict(state["schedule_discriminator"])
        generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        history, start_epoch, wall = state["history"], state["epoch"], state["wall_s"]
    net.to(device)

    bar = tqdm(range(start_epoch, tc.epochs), desc="training", disable=not progress, initial=start_epoch, total=tc.epochs)
    for epoch in bar:
        began = time.perf_counter()
        net.train()
        order = torch.randperm(len(train_x), generator=generator)
        sums = {}
        for k in range(0, len(order), tc.batch_size):
            x = train_x[order[k : k + tc.batch_size]]
            if tc.yaw_augment:
                x = _yaw_turn(x, generator)
            if tc.joint_swap > 0:
                x = _swap_joint(x, tc.joint_swap, generator)
            x = x.to(device)
            loss, parts, z = autoencoder_losses(net, x, offsets, parents)
            opt.zero_grad()
            loss.backward()
            opt.step()
            for _ in range(tc.discriminator_steps):
                d_loss = discriminator_loss(net, z, generator)
                opt_d.zero_grad()
                d_loss.backward()
                opt_d.step()
            for key, value in {**parts, "discriminator": d_loss.detach()}.items():
                sums[key] = sums.get(key, 0.0) + float(value) * len(x)
        schedule.step()
        schedule_d.step()
        net.eval()
        row = {"epoch": epoch + 1, **{k: v / len(train_x) for k, v in sums.items()}}
        if len(val_x):
            metrics = evaluate(model, val_x)
            row["val_position_cm"], row["val_rotation_deg"] = metrics["position_error_cm"], metrics["rotation_error_deg"]
        history.append({k: round(v, 5) if isinstance(v, float) else v for k, v in row.items()})
        wall += time.perf_counter() - began
        bar.set_postfix(rot=f"{row['rotation']:.4f}", pos=f"{row['position']:.4f}", prior=f"{row['prior']:.3f}",
                        val_cm=f"{row.get('val_position_cm', float('nan')):.2f}")
        if (epoch + 1) % tc.checkpoint_every == 0 or epoch + 1 == tc.epochs:
            net.cpu()
            torch.save({"model": net.state_dict(), "optimizer": opt.state_dict(),
                        "optimizer_discriminator": opt_d.state_dict(), "schedule": schedule.state_dict(),
                        "schedule_discriminator": schedule_d.state_dict(), "generator": generator.get_state(),
                        "torch_rng": torch.get_rng_state(), "history": history, "epoch": epoch + 1, "wall_s": wall},
                       checkpoint)
            net.to(device)
        if on_epoch is not None:
            on_epoch(history[-1])
    net.cpu().eval()

    card = {
        "skeleton": None,  # filled in by save_model
        "model_config": asdict(mc),
        "train_config": asdict(tc),
        "data": ranges,
        "training_windows": int(len(train_x)),
        "validation_windows": int(len(val_x)),
        "seed": tc.seed,
        "epochs": len(history),
        "wall_time_s": round(wall, 1),
        "command": command or " ".join(sys.argv),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, torch {torch.__version__}, {torch.get_num_threads()} threads, {device.type}",
        "metrics": {"validation": evaluate(model, val_x) if len(val_x) else None,
                    "validation_by_source": {}},
        "history": history,
    }
    for source, part in val_by_source.items():
        if len(part):
            card["metrics"]["validation_by_source"][source] = {
                k: v for k, v in evaluate(model, part).items() if k in ("windows", "position_error_cm", "rotation_error_deg")}
    save_model(model, out, card)
    return model
