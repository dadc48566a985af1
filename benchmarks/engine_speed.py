"""Engine step time on one CPU thread, as p50/p99 and headroom over the hop's time budget.

    python benchmarks/engine_speed.py [--model DIR] [--motion FILE] [--steps N]

Cases: plain autoencoding (enc = 1), joint orientation control at enc = int = 10 (right shoulder), joint
position control at png = 20 (right hand), both at once, the plain case again with the blend alone (no
notch after it: what the notch costs), orientation control again with the alignment (`Engine(align=0.5)`,
which a card gives a model that trembles under its controls: what its plain decode and second blend
cost) and with the paper's controls alone (no glide: what its plain pass costs), and the index build rate
(windows/s). ``--motion`` names the recording (a model of another skeleton needs one of its own).
Headroom = the hop's duration (4 frames at 50 fps = 80 ms) / p99. Goal: p99 <= 8 ms (10x headroom) for
each control alone; index build >= 2,000 windows/s.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import workbench as wb


def plain(engine):
    pass


def orientation(engine):
    engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=10, int=10)


def position(engine):
    """The grip (the engine's reach), at its default png."""
    engine.set_reach("right_hand", (-60, 0, 0), sca=1.0)


def papers_position(engine):
    engine.set_reach("right_hand", (-60, 0, 0), png=20, sca=1.0, method="paper")


def both(engine):
    orientation(engine)
    position(engine)


#: name: (the controls, the engine's options)
CASES = {
    "plain autoencoding (enc = 1)": (plain, {}),
    "orientation control, enc = int = 10": (orientation, {}),
    "position control, the grip (png 1)": (position, {}),
    "position control, the paper's (png 20)": (papers_position, {}),
    "both at once": (both, {}),
    "plain, the blend alone (notch=None)": (plain, {"notch": None}),
    "orientation, with the alignment (align=0.5)": (orientation, {"align": 0.5}),
    "orientation, no glide (glide=None)": (orientation, {"glide": None}),
}


def measure(engine, steps):
    for _ in range(20):
        engine.step()
    engine.step_times_ms.clear()
    for _ in range(steps):
        engine.step()
    ms = np.array(engine.step_times_ms)
    return np.percentile(ms, 50), np.percentile(ms, 99), ms.max()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=None)
    parser.add_argument("--motion", default="deepmimic:dance_b")
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args()
    model = wb.load_model(args.model)
    motion = wb.load_motion(args.motion)
    budget_ms = 4 / wb.FPS * 1e3
    print(f"model {model.path}, motion {motion.source} ({motion.n_frames} frames), 1 thread, {args.steps} steps each")
    with tempfile.TemporaryDirectory() as cache:
        import os

        os.environ["PUPPETEER_CACHE"] = cache
        for name, (setup, options) in CASES.items():
            engine = wb.Engine(model, motion, **options)
            setup(engine)
            p50, p99, worst = measure(engine, args.steps)
            print(f"{name:40s} p50 {p50:6.2f} ms  p99 {p99:6.2f} ms  max {worst:6.2f} ms  headroom {budget_ms / p99:5.1f}x")
        clips = [wb.load_motion(f"deepmimic:{c}") for c in ("dance_a", "dance_b", "dance_a")]
        if clips[0].skeleton.names != motion.skeleton.names:  # a model of another skeleton: its own recording
            clips = [motion]
        n = 0
        start = time.perf_counter()
        for clip in clips:
            index = wb.LatentIndex(model, clip, "right_hand", cache=False)
            n += len(index)
        rate = n / (time.perf_counter() - start)
    print(f"index build: {n} windows at {rate:,.0f} windows/s (goal >= 2,000)")


if __name__ == "__main__":
    main()
