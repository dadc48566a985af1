"""Does the hand get there? The reach's means against the paper's, on targets a hand visits and beyond.

    python benchmarks/reach.py [--model DIR --motion FILE ...] [--joint right_hand] [--targets 50] [--beyond 20]
                               [--means paper:20,grip:1]

For a model and its recordings (the shipped model on dance_a and dance_b by default), draws ``--targets``
targets at random within 10 cm of a recorded position of the joint, each played from one of several
playhead ranges (the whole recording, or a part of 40 frames that need not hold it), and ``--beyond``
targets 30–60 cm out from the joint's recorded positions. Each target is set after a second of plain
dancing and held for three. For each means (the paper's reach, the grip, with png 20 and fewer
neighbours), prints: the median over targets of the joint's median distance to its target from one
second after it was set (goal ≤ 10 cm), how many targets beyond reach end no farther than the nearest
recorded position plus 10 cm (goal: all), realism (the nearest-recorded-pose distance against the plain
stream's over the same frames, the whole hold; goal ≤ 1.5x) and the same from one second after the target
was set (the body's passage to the reach left out), smoothness (#16's acceleration against the
recording's, the whole hold; goal ≤ 1.5x) and the step's p50 and p99 (goal ≤ 8 ms), with the p99 against
the paper's in the same run. The figures are in docs/results.md, *The reach*.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))
import workbench as wb  # noqa: E402
from workbench.core.performance.perform import nearest_pose_cm, smoothness  # noqa: E402

#: (method, png) of each row; the first is the baseline the step's time is compared with
MEANS = (("paper", 20), ("paper", 2), ("grip", 20), ("grip", 5), ("grip", 2), ("grip", 1))
WARM, HOLD, SETTLE = 50, 150, 50  # frames: plain before the target, held after it, not measured after it
PART = 40  # frames of a playhead range that is not the whole recording


def near_targets(motion, point, rng, n):
    """``n`` (target, playhead range) pairs: a recorded position of ``point`` moved up to 10 cm."""
    recorded = motion.positions()[:, point]
    out = []
    for k in range(n):
        offset = rng.normal(size=3)
        offset *= rng.uniform(0, 10) / np.linalg.norm(offset)
        start = int(rng.integers(0, motion.n_frames - PART))
        out.append(
            (recorded[rng.integers(motion.n_frames)] + offset, (0, motion.n_frames) if k % 2 == 0 else (start, start + PART))
        )
    return out


def far_targets(motion, point, rng, n):
    """``n`` (target, range) pairs 30–60 cm out from the recorded positions (away from their middle)."""
    recorded = motion.positions()[:, point]
    middle = recorded.mean(0)
    out = []
    while len(out) < n:
        at = recorded[rng.integers(motion.n_frames)]
        out_dir = (at - middle) / np.linalg.norm(at - middle)
        target = at + out_dir * rng.uniform(30, 60)
        if np.linalg.norm(recorded - target, axis=1).min() >= 25:
            out.append((target, (0, motion.n_frames)))
    return out


def played(model, motion, joint, target, frames, method=None, png=20):
    engine = wb.Engine(model, motion)
    engine.set_playhead(start=frames[0], stop=frames[1])
    engine.render(WARM)
    if target is not None:
        engine.set_reach(joint, target, png=min(png, len(engine.index_for(joint))), sca=1.0, method=method)
    out = engine.render(HOLD)
    return out.positions, list(engine.step_times_ms)[-HOLD // engine.hop :]


def measure(model, motions, joint, n_near, n_far, means=MEANS, seed=0):
    rows = {}
    for method, png in means:
        near, far, realism, settled, smooth, times = [], [], [], [], [], []
        for motion in motions:
            rng = np.random.default_rng(seed)
            point = motion.skeleton.index(joint)
            recorded = motion.positions()[:, point]
            for kind, targets in (
                ("near", near_targets(motion, point, rng, n_near)),
                ("far", far_targets(motion, point, rng, n_far)),
            ):
                for target, frames in targets:
                    positions, steps = played(model, motion, joint, target, frames, method, png)
                    plain, _ = played(model, motion, joint, None, frames)
                    distance = float(np.median(np.linalg.norm(positions[SETTLE:, point] - target, axis=1)))
                    if kind == "near":
                        near.append(distance)
                        realism.append(nearest_pose_cm(positions, motion) / nearest_pose_cm(plain, motion))
                        settled.append(nearest_pose_cm(positions[SETTLE:], motion) / nearest_pose_cm(plain[SETTLE:], motion))
                        smooth.append(smoothness(positions, motion)["acceleration_ratio"])
                    else:
                        far.append(distance <= np.linalg.norm(recorded - target, axis=1).min() + 10)
                    times += steps
        rows[(method, png)] = dict(
            near=np.median(near),
            near_p90=np.percentile(near, 90),
            far=(sum(far), len(far)),
            realism=np.mean(realism),
            settled=np.mean(settled),
            smooth=np.mean(smooth),
            p50=np.percentile(times, 50),
            p99=np.percentile(times, 99),
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", help="a model directory (default: the shipped model)")
    parser.add_argument("--motion", action="append", help="a recording of the model's skeleton (default: dance_a and dance_b)")
    parser.add_argument("--joint", default="right_hand")
    parser.add_argument("--targets", type=int, default=50, help="targets near recorded positions, in all")
    parser.add_argument("--beyond", type=int, default=20, help="targets beyond the recorded reach, in all")
    parser.add_argument(
        "--means",
        type=lambda text: tuple((m, int(png)) for m, png in (pair.split(":") for pair in text.split(","))),
        default=MEANS,
        help="method:png pairs, the first the baseline (default: all of MEANS)",
    )
    args = parser.parse_args()
    model = wb.load_model(args.model)
    motions = [wb.load_motion(m) for m in (args.motion or ["deepmimic:dance_a", "deepmimic:dance_b"])]
    rows = measure(model, motions, args.joint, -(-args.targets // len(motions)), -(-args.beyond // len(motions)), args.means)
    base = rows[args.means[0]]["p99"]
    print(f"model {args.model or 'models/default'}, {', '.join(m.source for m in motions)}, the {args.joint}")
    print(
        "| means | png | to target, median (p90) | beyond reach within +10 cm | realism (from 1 s after) | smoothness "
        "| step p50 / p99 | p99 vs paper |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for (method, png), r in rows.items():
        print(
            f"| {method} | {png} | {r['near']:.1f} cm ({r['near_p90']:.1f}) | {r['far'][0]} of {r['far'][1]} | {r['realism']:.2f}x ({r['settled']:.2f}x) | "
            f"{r['smooth']:.2f}x | {r['p50']:.2f} / {r['p99']:.2f} ms | {r['p99'] / base:.2f}x |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
