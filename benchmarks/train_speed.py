"""Training time and validation error: the default settings against the loop of before #40 (batches of 32).

    python benchmarks/train_speed.py [--minutes-of-data 5] [--windows-seen N] [--means B:LR:T,...]
                                     [--w-steady W [--w-position P] [--steady-threads T]] [--no-before] [--page]
                                     [--seed 0] [--out DIR]

The data is what a workshop brings: five minutes of 50 fps mocap of one 31-joint skeleton, built from the
two CMU recordings this machine has (01_01.bvh, 01_03.bvh, Debian's assimp-testmodels, 60 s together).
Each is also played at 0.8x, 0.9x, 1.1x and 1.25x speed (resampled by time from its 120 fps frames: the
same dancer moving slower or faster), alternating files and speeds until the minutes are reached: 5
minutes take all ten (5.1 minutes). A copy's validation part (its last 15 %) is the same moments of the
dance as the original's, so no training window of one copy holds another's validation frames (to within
a frame). Every run mirrors every clip, so it learns from ten minutes.

First the cost of the work: one batch (both players) by batch size and threads, as ms, windows/s and
GFLOP/s (the network's matrix products, `flops_per_window`), beside the ceiling, the machine's own matmul
of the LSTM's gates at that batch. Then each run trains the project's way (`wb.train`: the end of every
clip held out for validation) and reports its wall time (loading the windows to the model written),
epochs and the validation errors of the model it writes, from `wb.evaluate` on the whole validation
split; the default's line says when it first validated as well as the loop of before #40 ended.
Beside each run, the training's own measure of the body under a held joint and a reach without the
alignment (the largest of its figures, #16's goal 1.5) and the share the card aligns at for it.
``--page`` trains with the workbench page open beside it, dancing with its sound on (`soak.page_beside`),
and prints what the page drew and whether its sound ran dry: the plan must hold there too (#40).
``--means`` adds runs of other batch sizes, learning rates and threads, each on its own; ``--w-steady`` one
with the steady loss, its position loss at ``--w-position``, on ``--steady-threads`` torch threads
(models/README.md, *A body that stays smooth under control*).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path

import torch
from soak import page_beside

import workbench as wb
from workbench.core.motion import FPS
from workbench.core.performance.perform import TREMBLES, worst_tremor
from workbench.core.training.fitting import _Trainer

CMU = Path("/usr/share/assimp/models/BVH")
SPEEDS = (1.0, 0.8, 0.9, 1.1, 1.25)


def workshop_data(minutes: float) -> list[wb.Motion]:
    """Whole clips of the two CMU files at the speeds above, until they hold ``minutes`` of 50 fps motion."""
    originals = [wb.load_motion(CMU / name, fps=None) for name in ("01_01.bvh", "01_03.bvh")]
    clips = []
    for speed in SPEEDS:
        for m in originals:
            if sum(c.n_frames for c in clips) >= minutes * 60 * FPS:
                return clips
            clips.append(replace(m, fps=m.fps * speed, source=f"{m.source} at {speed:g}x").resampled(FPS))
    return clips


def batch_ms(clips, batch_sizes, threads=(1, 2), w_steady: float = 0.0) -> dict:
    """Milliseconds of one training batch (both players) for each batch size and thread count, with the
    steady loss at ``w_steady``."""
    config = wb.ModelConfig(n_joints=clips[0].skeleton.n_joints, w_steady=w_steady)
    x = torch.from_numpy(wb.windows(clips[0].rotations, config.training_frames)).float()
    before, out = torch.get_num_threads(), {}
    torch.set_flush_denormal(True)  # as training does (workbench.core.training.fitting.fit)
    for n in threads:
        torch.set_num_threads(n)
        for b in batch_sizes:
            trainer = _Trainer(
                wb.AdversarialAutoencoder(config), wb.TrainConfig(batch_size=b), 1, clips[0].skeleton, torch.device("cpu")
            )
            generator = torch.Generator().manual_seed(0)
            trainer.step(x[:b], generator)
            began = time.perf_counter()
            for k in range(20):
                start = k * b % (len(x) - b)
                trainer.step(x[start : start + b], generator)
            out[b, n] = (time.perf_counter() - began) / 20 * 1e3
    torch.set_num_threads(before)
    torch.set_flush_denormal(False)
    return out


def flops_per_window(mc: wb.ModelConfig) -> float:
    """Floating-point operations of one window through the network's matrix products, forward and backward
    (the backward pass about twice the forward): what a window costs at the least, whatever else runs."""
    pose, h, dense, latent, judge = mc.n_joints * 4, mc.hidden, mc.dense, mc.latent_dim, mc.disc_hidden

    def lstm(inputs):  # the four gates of every layer at every frame
        return 2 * 4 * h * ((inputs + h) + (mc.lstm_layers - 1) * 2 * h) * mc.seq_len

    autoencoder = lstm(pose) + lstm(dense) + 2 * (h * dense + dense * latent + latent * dense + mc.seq_len * h * pose)
    discriminator = 3 * 2 * (latent * judge + judge * judge + judge)  # the prior's verdict, then real and fake
    return 3 * (autoencoder + discriminator)


def matmul_gflops(mc: wb.ModelConfig, batch: int, threads: int) -> float:
    """GFLOP/s of the loop's largest matrix product at this batch: the LSTM's gates over every frame of
    ``batch`` windows, ``(batch * frames, pose + hidden) @ (pose + hidden, 4 * hidden)``; the ceiling."""
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    a, b = torch.randn(batch * mc.seq_len, mc.n_joints * 4 + mc.hidden), torch.randn(mc.n_joints * 4 + mc.hidden, 4 * mc.hidden)
    a @ b
    n, began = 0, time.perf_counter()
    while n < 10 or time.perf_counter() - began < 0.3:
        a @ b
        n += 1
    seconds = (time.perf_counter() - began) / n
    torch.set_num_threads(before)
    return 2 * a.shape[0] * a.shape[1] * b.shape[1] / seconds / 1e9


#: the loop's settings before #40 (batches of 32 on one thread): what the default settings are measured against
BEFORE_40 = {"batch_size": 32, "lr": 2e-3, "threads": 1, "windows_seen": 1_600_000}


def run(label: str, clips, config: wb.TrainConfig, out: Path, model_config: wb.ModelConfig | None = None) -> dict:
    """Train, resuming from the checkpoint a stopped benchmark left in ``out``; the card's figures and, for
    every epoch, the wall time and validation error. The wall time is this call's (preparing the windows to
    the model written) plus the epochs of the calls before. ``tremor``: the training's own measure of the
    body under the controls without the alignment (`perform.alignment_for`), the largest of its figures."""
    checkpoint = out / label / "checkpoint.pt"
    earlier = torch.load(checkpoint, weights_only=True)["wall_s"] if checkpoint.is_file() else 0.0
    began, epochs, plans = time.perf_counter(), [], []
    model = wb.train(
        clips,
        out / label,
        model_config=model_config,
        train_config=config,
        resume=checkpoint.is_file(),
        command=f"benchmarks/train_speed.py ({label})",
        on_epoch=lambda row: epochs.append((earlier + time.perf_counter() - began, row["val_position_cm"])),
        on_plan=plans.append,
    )
    card, wall = model.card, earlier + time.perf_counter() - began
    metrics = card["metrics"]["validation"]
    return {
        "label": label,
        "wall_s": wall,
        "resumed": earlier > 0,
        "epochs": card["epochs"],
        "max_epochs": card["max_epochs"],
        "best_epoch": card["best_epoch"],
        "estimate_s": plans[0]["estimated_s"] if plans else 0.0,  # the plan said before the first epoch, measure and all
        "per_epoch_s": card["wall_time_s"] / card["epochs"],
        "windows_per_epoch": card["windows_per_epoch"],
        "val_cm": metrics["position_error_cm"],
        "val_deg": metrics["rotation_error_deg"],
        "by_time": epochs,
        "tremor": worst_tremor(card["engine"]["acceleration_ratio"]) if "engine" in card else None,
        "align": card.get("engine", {}).get("align"),
    }


def reached(r: dict, cm: float) -> str:
    """When run ``r`` first validated within ``cm``, in words."""
    at = next((seconds for seconds, error in r["by_time"] if error <= cm), None)
    return f"{at / 60:.1f} min" if at is not None else "never"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes-of-data", type=float, default=5.0)
    parser.add_argument("--windows-seen", type=int, help="cap every run at this many windows (a quick check)")
    parser.add_argument(
        "--means",
        default="",
        help="more runs beside the two, each BATCH:LR:THREADS (e.g. 128:4e-3:2,256:6e-3:2): each means on its own",
    )
    parser.add_argument(
        "--w-steady",
        type=float,
        help="one more run, the default settings with the steady loss at this weight (ModelConfig.w_steady)",
    )
    parser.add_argument(
        "--w-position",
        type=float,
        help="the position loss's weight in the steady loss's run (models/README.md recommends 1.5 beside it)",
    )
    parser.add_argument(
        "--steady-threads",
        type=int,
        default=1,
        help="torch threads of the steady loss's run, whose batch holds the pairs beside the windows (models/README.md: two did not reliably pay)",
    )
    parser.add_argument(
        "--no-before", action="store_true", help="leave out the loop of before #40 (run only where the defaults differ from it)"
    )
    parser.add_argument(
        "--page", action="store_true", help="train with the workbench page open beside, dancing with its sound on"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="of every run's weights, windows and augmentations: how much the validation error varies from run to run",
    )
    parser.add_argument(
        "--out",
        help="where to write the models (default: a temporary directory); run again "
        "with the same --out to go on from the checkpoints of a benchmark that was stopped",
    )
    args = parser.parse_args()
    clips = workshop_data(args.minutes_of_data)
    seconds = sum(c.n_frames for c in clips) / FPS
    print(
        f"data: {len(clips)} clips of {clips[0].skeleton.n_joints} joints, {seconds / 60:.2f} minutes at 50 fps "
        f"(mirrored in training): " + ", ".join(Path(c.source).name for c in clips),
        flush=True,
    )
    mc = wb.ModelConfig(n_joints=clips[0].skeleton.n_joints)
    work = flops_per_window(mc)
    times = batch_ms(clips, batch_sizes=(32, 64, 128, 256, 512))
    print(
        f"one batch (both players), {work / 1e6:.1f} MFLOP a window in the matrix products; the ceiling is the "
        "matmul of the LSTM's gates at that batch"
    )
    print("| batch | threads | ms a batch | windows/s | GFLOP/s | the ceiling's GFLOP/s |\n|---|---|---|---|---|---|")
    for (b, n), ms in sorted(times.items()):
        rate = b / ms * 1e3
        print(f"| {b} | {n} | {ms:.1f} | {rate:.0f} | {rate * work / 1e9:.1f} | {matmul_gflops(mc, b, n):.0f} |", flush=True)
    if args.w_steady:
        threads = sorted({1, args.steady_threads})
        steady = batch_ms(clips, (128,), threads, args.w_steady)
        again = batch_ms(clips, (128,), (1,))[128, 1]
        print(
            f"with the steady loss at {args.w_steady:g}, a batch of 128: "
            + ", ".join(f"{steady[128, n]:.1f} ms on {n} thread{'s' * (n > 1)}" for n in threads)
            + f"; {again:.1f} without it on one, measured after"
        )
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    cap = {"windows_seen": args.windows_seen} if args.windows_seen else {}
    configs = {"default settings": wb.TrainConfig(seed=args.seed, **cap)}
    before = not args.no_before and wb.TrainConfig(**BEFORE_40) != wb.TrainConfig()  # no run twice over
    if before:
        configs["before #40"] = wb.TrainConfig(seed=args.seed, **{**BEFORE_40, **cap})
    for means in filter(None, args.means.split(",")):
        batch, lr, threads = means.split(":")
        configs[f"batch {batch}, lr {lr}, {threads} threads"] = wb.TrainConfig(
            batch_size=int(batch), lr=float(lr), threads=int(threads), seed=args.seed, **cap
        )
    model_configs = {}
    if args.w_steady:
        position = {} if args.w_position is None else {"w_position": args.w_position}
        label = f"steady loss {args.w_steady:g}" + (f", position loss {args.w_position:g}" if position else "")
        label += f", {args.steady_threads} threads" if args.steady_threads > 1 else ""
        configs[label] = wb.TrainConfig(seed=args.seed, threads=args.steady_threads, **cap)
        model_configs[label] = wb.ModelConfig(w_steady=args.w_steady, **position)
    runs = []
    with tempfile.TemporaryDirectory() as tmp, ExitStack() as beside:
        page = beside.enter_context(page_beside(Path(tmp))) if args.page else None
        for label, config in configs.items():
            r = run(label, clips, config, Path(args.out or tmp), model_configs.get(label))
            runs.append(r)
            print(
                f"{label}: {r['wall_s'] / 60:.1f} min ({r['wall_s']:.0f} s; the plan said {r['estimate_s']:.0f} s), "
                f"{r['epochs']} of at most {r['max_epochs']} epochs of {r['windows_per_epoch']} windows "
                f"({r['per_epoch_s']:.2f} s each), the best at epoch {r['best_epoch']}: validation {r['val_cm']:.2f} cm, "
                f"{r['val_deg']:.2f} deg; load average {os.getloadavg()[0]:.2f}"
                + (" (resumed after a stop)" if r["resumed"] else "")
                + (
                    f"; under the controls, without the alignment, up to {r['tremor']:.2f} times the recording's "
                    f"acceleration (goal at most {TREMBLES:g}): "
                    + (f"the card aligns it at {r['align']}" if r["align"] else "no alignment")
                    if r["tremor"] is not None
                    else ""
                ),
                flush=True,
            )
            if page is not None:
                print(f"  the page beside it, since it opened: {page()}", flush=True)
    new = runs[0]
    print(f"goal, at most 8 min: {new['wall_s'] / 60:.1f} min, {'met' if new['wall_s'] <= 480 else 'NOT met'}")
    if before:
        old = runs[1]
        print(
            f"the loop of before #40 validated {old['val_cm']:.2f} cm in {old['wall_s'] / 60:.1f} min; the default "
            f"settings reached that in {reached(new, old['val_cm'])} and ended at {new['val_cm'] / old['val_cm']:.3f} "
            f"of it ({new['val_cm']:.2f} cm), {old['wall_s'] / new['wall_s']:.1f}x faster"
        )


if __name__ == "__main__":
    main()
