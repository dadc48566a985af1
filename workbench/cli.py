"""The ``puppeteer`` command."""

from __future__ import annotations

import argparse
import sys

from .core import deepmimic
from .core.errors import WorkbenchError
from .core.motion import load_motion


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="puppeteer", description="Puppeteer an artificial dancer.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a motion's skeleton, frames, frame rate, duration and unit")
    info.add_argument("motion", nargs="?", help="a .bvh or DeepMimic .txt file, or a bundled name such as deepmimic:dance_a")
    info.add_argument("--list", action="store_true", help="list the bundled clips")
    info.add_argument("--fps", type=float, default=50.0, help="resample to this frame rate first (default 50)")
    info.add_argument("--unit", default="auto", help="length unit of a BVH file: m, cm, mm, inch, cmu or auto")
    info.set_defaults(run=_info)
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
