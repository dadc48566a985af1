"""Training time and validation error: the default settings against the fixed 200 epochs of before #15.

    python benchmarks/train_speed.py [--minutes-of-data 5] [--baseline-epochs 200] [--windows-seen N] [--seed 0]

The data is what a workshop brings: five minutes of 50 fps mocap of one 31-joint skeleton, built from the
two CMU recordings this machine has (01_01.bvh, 01_03.bvh, Debian's assimp-testmodels, 60 s together).
Each is also played at 0.8x, 0.9x, 1.1x and 1.25x speed (resampled by time from its 120 fps frames: the
same dancer moving slower or faster), alternating files and speeds until the minutes are reached: 5
minutes take all ten (5.1 minutes). A copy's validation part (its last 15 %) is the same moments of the
dance as the original's, so no training window of one copy holds another's validation frames (to within
a frame). Both runs mirror every clip, so they learn from ten minutes. Each run trains the project's
way (`wb.train`: the end of every clip held out for validation) and reports its wall time (loading the
windows to the model written), epochs, and the validation errors of the model it writes, from
`wb.evaluate` on the whole validation split; the baseline also its last epoch's, the model it wrote
before #15. A smaller run checks it quickly (``--minutes-of-data 1
--baseline-epochs 10 --windows-seen 100000``, a few minutes); the baseline's time is then extrapolated to
200 epochs, its error is not.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

import workbench as wb
from workbench.core.motion import FPS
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


def batch_ms(clips, batch_sizes=(16, 32, 64, 128), threads=(1, 2)) -> dict:
    """Milliseconds of one training batch (both players) for each batch size and thread count."""
    x = torch.from_numpy(wb.windows(clips[0].rotations, 8)).float()
    config = wb.ModelConfig(n_joints=clips[0].skeleton.n_joints)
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


def run(label: str, clips, config: wb.TrainConfig, out: Path) -> dict:
    """Train, resuming from the checkpoint a stopped benchmark left in ``out``; the card's figures. The wall
    time is this call's (preparing the windows to the model written) plus the epochs of the calls before."""
    checkpoint = out / label / "checkpoint.pt"
    earlier = torch.load(checkpoint, weights_only=True)["wall_s"] if checkpoint.is_file() else 0.0
    began = time.perf_counter()
    model = wb.train(
        clips, out / label, train_config=config, resume=checkpoint.is_file(), command=f"benchmarks/train_speed.py ({label})"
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
        "estimate_s": card["estimated_time_s"],
        "per_epoch_s": card["wall_time_s"] / card["epochs"],
        "windows_per_epoch": card["windows_per_epoch"],
        "val_cm": metrics["position_error_cm"],
        "val_deg": metrics["rotation_error_deg"],
        "last_cm": card["history"][-1]["val_position_cm"],
        "last_deg": card["history"][-1]["val_rotation_deg"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes-of-data", type=float, default=5.0)
    parser.add_argument("--baseline-epochs", type=int, default=200, help="0: the default settings only")
    parser.add_argument("--windows-seen", type=int, help="cap the default settings' run at this many windows (a quick check)")
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="of both runs' weights, windows and augmentations: how much the validation error varies from run to run",
    )
    parser.add_argument(
        "--out",
        help="where to write the two models (default: a temporary directory); run again "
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
    times = batch_ms(clips)
    for n in sorted({n for _, n in times}):
        print(
            f"one batch, {n} thread{'s' * (n > 1)}: "
            + ", ".join(f"{b} windows {ms:.1f} ms ({ms / b * 1e3:.0f} us each)" for (b, m), ms in times.items() if m == n)
        )
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    configs = {"default settings": wb.TrainConfig(seed=args.seed)}
    if args.windows_seen:
        configs = {
            f"default settings, at most {args.windows_seen} windows": wb.TrainConfig(
                windows_seen=args.windows_seen, seed=args.seed
            )
        }
    if args.baseline_epochs:  # TrainConfig's defaults before #15
        configs[f"before #15, {args.baseline_epochs} epochs"] = wb.TrainConfig(
            epochs=args.baseline_epochs, patience=0, window_stride=1, batch_size=32, lr=1e-3, seed=args.seed
        )
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, config in configs.items():
            r = run(label, clips, config, Path(args.out or tmp))
            runs.append(r)
            print(
                f"{label}: {r['wall_s'] / 60:.1f} min ({r['wall_s']:.0f} s; estimated {r['estimate_s']:.0f} s), "
                f"{r['epochs']} of at most {r['max_epochs']} epochs of {r['windows_per_epoch']} windows "
                f"({r['per_epoch_s']:.2f} s each), the best at epoch {r['best_epoch']}: validation {r['val_cm']:.2f} cm, "
                f"{r['val_deg']:.2f} deg; load average {os.getloadavg()[0]:.2f}"
                + (" (resumed after a stop)" if r["resumed"] else ""),
                flush=True,
            )
    new = runs[0]
    print(f"goal, at most 15 min: {new['wall_s'] / 60:.1f} min, {'met' if new['wall_s'] <= 900 else 'NOT met'}")
    if len(runs) > 1:
        base = runs[1]
        full = base["wall_s"] * 200 / args.baseline_epochs
        note = "" if args.baseline_epochs == 200 else f" (extrapolated from {args.baseline_epochs} epochs)"
        print(
            f"baseline, 200 epochs: {full / 60:.1f} min{note}; the default settings take {new['wall_s'] / full:.2f} "
            f"of it ({full / new['wall_s']:.1f}x faster)"
        )
        print(
            f"the baseline's last epoch (the model it wrote before #15): {base['last_cm']:.2f} cm, {base['last_deg']:.2f} deg"
            + ("" if args.baseline_epochs == 200 else f", after only {args.baseline_epochs} epochs")
        )
        for name, cm, deg in (("last", base["last_cm"], base["last_deg"]), ("best", base["val_cm"], base["val_deg"])):
            print(
                f"validation error, default settings / the baseline's {name} epoch: {new['val_cm'] / cm:.3f} (position), "
                f"{new['val_deg'] / deg:.3f} (rotation)"
            )


if __name__ == "__main__":
    main()
