"""The ``puppeteer`` command."""

from __future__ import annotations

import argparse
import sys

from .core import deepmimic
from .core.errors import WorkbenchError
from .core.model import ModelConfig
from .core.motion import load_motion
from .core.training import TrainConfig


def _info(args) -> int:
    if args.list:
        for name, path in deepmimic.bundled_clips().items():
            print(f"{deepmimic.PREFIX}{name}\t{path}")
        return 0
    if not args.motion:
        raise SystemExit("puppeteer info: give a MOTION (a .bvh or DeepMimic .txt file, or a bundled name), or --list")
    native = load_motion(args.motion, fps=None, unit=args.unit)
    motion = native if args.fps is None else native.resampled(args.fps)
    skel = motion.skeleton
    print(f"motion:   {motion.source}")
    print(f"frames:   {motion.n_frames} at {motion.fps:g} fps ({native.n_frames} at {native.fps:.4g} fps in the source)")
    print(f"duration: {motion.duration:.3f} s")
    print(f"unit:     {native.unit} in the source, shown here in cm")
    print(f"skeleton: {skel.n_joints} joints, {len(skel.site_names)} end sites")
    for i, name in enumerate(skel.names):
        kind = "joint" if i < skel.n_joints else "site "
        parent = skel.names[skel.parents[i]] if skel.parents[i] >= 0 else "-"
        common = [k for k, v in skel.aliases.items() if v == name]
        x, y, z = skel.offsets[i]
        print(f"  {i:3d} {kind} {name:<24} parent {parent:<24} offset {x:8.2f} {y:8.2f} {z:8.2f}"
              + (f"  = {', '.join(common)}" if common else ""))
    return 0


def _train(args) -> int:
    sources = args.motion
    if sources == ["deepmimic:all"]:
        sources = [deepmimic.PREFIX + name for name in deepmimic.bundled_clips()]
    from .core.training import train

    model = train(
        sources, args.out,
        ModelConfig(seq_len=args.seq_len, latent_dim=args.latent, hidden=args.hidden, lstm_layers=args.layers, dense=args.hidden),
        TrainConfig(epochs=args.epochs, seed=args.seed, mirror=not args.no_mirror, yaw_augment=not args.no_yaw,
                    device=args.device, batch_size=args.batch_size, lr=args.lr),
        resume=args.resume, command="puppeteer " + " ".join(sys.argv[1:]),
    )
    _print_metrics(model.card["metrics"]["validation"], "validation")
    print(f"wrote {model.path}")
    return 0


def _print_metrics(metrics, title):
    if not metrics:
        print(f"{title}: no windows")
        return
    mean, std = metrics["latent_mean"], metrics["latent_std"]
    print(f"{title}: {metrics['windows']} windows")
    print(f"  position error  {metrics['position_error_cm']:.2f} cm (mean over points and frames, relative to the root)")
    print(f"  rotation error  {metrics['rotation_error_deg']:.2f} deg (mean over joints and frames)")
    print(f"  latent mean     {min(mean):+.3f} .. {max(mean):+.3f} over {len(mean)} dimensions")
    print(f"  latent std      {min(std):.3f} .. {max(std):.3f}")


def _eval(args) -> int:
    from .core.model_file import check_motion_fits, load_model
    from .core.motion import windows
    from .core.training import evaluate

    model = load_model(args.model)
    motion = load_motion(args.motion)
    check_motion_fits(model.skeleton, motion)
    a, b = _frame_range(args.frames, motion.n_frames)
    _print_metrics(evaluate(model, windows(motion.rotations[a:b], model.config.seq_len)), f"{motion.source} frames {a}:{b}")
    return 0


def _frame_range(text, n_frames):
    if not text:
        return 0, n_frames
    try:
        a, b = (int(v) if v else None for v in text.split(":"))
    except ValueError:
        raise WorkbenchError(f"--frames {text!r}: expected A:B, whole frame numbers at 50 fps") from None
    a, b = slice(a, b).indices(n_frames)[:2]
    if b <= a:
        raise WorkbenchError(f"--frames {text!r}: an empty range of a motion of {n_frames} frames")
    return a, b


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="puppeteer", description="Puppeteer an artificial dancer.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a motion's skeleton, frames, frame rate, duration and unit")
    info.add_argument("motion", nargs="?", help="a .bvh or DeepMimic .txt file, or a bundled name such as deepmimic:dance_a")
    info.add_argument("--list", action="store_true", help="list the bundled clips")
    info.add_argument("--fps", type=float, default=50.0, help="resample to this frame rate first (default 50)")
    info.add_argument("--unit", default="auto", help="length unit of a BVH file: m, cm, mm, inch, cmu or auto")
    info.set_defaults(run=_info)

    tr = sub.add_parser("train", help="train the autoencoder on motions and write a model directory")
    tr.add_argument("motion", nargs="+", help="motion files or bundled names; deepmimic:all for every bundled clip")
    tr.add_argument("--out", required=True, help="the model directory to write (weights, card, checkpoint)")
    tr.add_argument("--epochs", type=int, default=TrainConfig.epochs)
    tr.add_argument("--seq-len", type=int, default=ModelConfig.seq_len, help="frames per window, at 50 fps")
    tr.add_argument("--latent", type=int, default=ModelConfig.latent_dim, help="latent dimensions")
    tr.add_argument("--hidden", type=int, default=ModelConfig.hidden, help="LSTM units (and dense units)")
    tr.add_argument("--layers", type=int, default=ModelConfig.lstm_layers, help="LSTM layers in the encoder and in the decoder")
    tr.add_argument("--batch-size", type=int, default=TrainConfig.batch_size)
    tr.add_argument("--lr", type=float, default=TrainConfig.lr)
    tr.add_argument("--seed", type=int, default=TrainConfig.seed)
    tr.add_argument("--no-mirror", action="store_true", help="do not add left/right mirrored copies")
    tr.add_argument("--no-yaw", action="store_true", help="do not turn training windows about the vertical")
    tr.add_argument("--device", default="auto", help="cpu, cuda or auto (CUDA when present)")
    tr.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    tr.set_defaults(run=_train)

    ev = sub.add_parser("eval", help="print a model's metrics on a motion of its skeleton")
    ev.add_argument("model", help="a model directory")
    ev.add_argument("motion", help="a motion file or bundled name")
    ev.add_argument("--frames", help="A:B, a frame range at 50 fps (default: all)")
    ev.set_defaults(run=_eval)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except WorkbenchError as exc:
        print(f"puppeteer {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
