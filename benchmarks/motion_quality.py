"""Does the dancer move like the dancer? Smoothness of the stream, reconstruction and the latent prior.

    python benchmarks/motion_quality.py [--model DIR ...] [--frames 1000] [--hop 4]

For each model (default: the shipped one), on each bundled dance clip and, for a model of another
skeleton, on the clips it was trained on that fit it: 1000 frames of the stream (enc = 1, no control;
then orientation control at enc = int = 10 and position control at png 20, sca 1, each with four poses or
targets, `perform.HELD_POSES` and `perform.REACHES`, and their mean and largest figures), against the
recording as the stream plays it (looped to the same length: the short clips loop many times, and each
loop's jump from the last frame to the first counts on both sides), in positions relative to the root (cm):

- the mean joint acceleration (cm/s², every point and frame) and its ratio to the recording's
  (goal #16: within 1.15x plain, 1.5x with a control);
- for the plain stream, the same ratio with both below 8 Hz (`MOVEMENT_HZ`): a recording with much jitter
  above it (the CMU files) makes any smooth stream's ratio small, so whether the stream moves less than
  the dancer shows here;
- the share of the velocity's energy within 1 Hz of the hop frequency (12.5 Hz at hop 4, where the
  blender's overlapping windows wobble when they disagree) and its ratio to the recording's (goal: 2x).

Each stream is measured four times: with the paper's blend and controls alone, with the notch at the hop
frequency that the engine puts after the blend (`HopNotch`, pole ``Engine.NOTCH``; ``--notch`` sets
another pole), with the notch and the engine's glide of what the controls add (`step.glide`, pole
``Engine.GLIDE``; ``--glide``), as the engine plays, and with these and the alignment of each controlled
sequence with the stream (`step.align`, at the least of `perform.ALIGN_SHARES`; ``--align``), which the
engine applies to a model whose card gives it (`perform.alignment_for`).

``--hop`` sets the blending hop: 4 frames is the paper's (every frame a blend of two windows); at 2 every
frame is a blend of four, for twice the steps a second (its band is then at 25 Hz).

Then the model's validation figures as its card computed them (the last 15 % of every clip, never trained
on): position and rotation error, and the range over dimensions of the latent mean and standard deviation
(goals: 3 cm, 5 degrees, mean within +-0.25, std within 0.6 .. 1.4), recomputed here from the same windows;
and the same figures on the windows it was trained on. The validation windows are few (the ends of the
clips), so their latent means stray even where the prior holds: as a yardstick, the number of means outside
±0.25 on stretches of the training part cut as the validation part is (`SLICES`).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import workbench as wb
from workbench.core.motion import FPS, windows
from workbench.core.performance.perform import (
    ALIGN_SHARES,
    HELD_POSES,
    REACHES,
    acceleration,
    controlled_stream,
    hop_band_share,
    judged_clips,
)
from workbench.core.training import evaluate, split_by_time

#: where human movement ends and a recording's jitter begins (Hz): the plain stream's acceleration is measured
#: again below it, since a recording with much above it (marker jitter) makes any smooth stream look damped
MOVEMENT_HZ = 8.0
#: stretches of the training part, cut as the validation part is, on which the prior's figure is taken again: how
#: far that figure moves on so few windows where the prior holds on the whole
SLICES = 12
#: the controls each stream is measured under (`perform.HELD_POSES`, `perform.REACHES`)
CONTROLS = [("plain", None)] + [("orientation", o) for o in HELD_POSES] + [("position", r) for r in REACHES]


def below(positions: np.ndarray, hz: float = MOVEMENT_HZ) -> np.ndarray:
    """``positions (T, P, 3)`` with what is above ``hz`` taken out (zero-phase 4th-order Butterworth)."""
    from scipy.signal import butter, sosfiltfilt

    return sosfiltfilt(butter(4, hz, fs=FPS, output="sos"), positions, axis=0)


def split_windows(model, part: int, rng=None) -> np.ndarray:
    """The model's validation windows (``part`` 1) or training windows (0), split as its card's training
    split them; with ``rng`` (and ``part`` 0), from each clip's training part only a stretch as long as its
    validation part, at a random place."""
    tc = model.card["train_config"]
    seq = model.config.seq_len
    parts = []
    for source in tc["sources"]:
        motion = wb.load_motion(source)
        split = split_by_time(motion, seq, tc["val_fraction"])
        a, b = split[part]
        if rng is not None:
            n = split[1][1] - split[1][0]
            a = int(rng.integers(a, max(a, b - n) + 1))
            b = a + n
        for version in (
            [motion, motion.mirrored()] if tc["mirror"] else [motion]
        ):  # as training held them out (training._training_data)
            parts.append(windows(version.rotations[a:b], seq))
    return np.concatenate(parts)


def means_outside(model, x: np.ndarray) -> int:
    return int((abs(np.asarray(evaluate(model, x)["latent_mean"])) > 0.25).sum())


def latent_ranges(metrics: dict) -> str:
    mean, std = np.asarray(metrics["latent_mean"]), np.asarray(metrics["latent_std"])
    return (
        f"latent mean {mean.min():+.2f} .. {mean.max():+.2f}, std {std.min():.2f} .. {std.max():.2f}"
        f" ({int((abs(mean) > 0.25).sum())} and {int(((std < 0.6) | (std > 1.4)).sum())} of {len(mean)} dimensions outside)"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", help="a model directory (default: the shipped model); may be repeated")
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--hop", type=int, default=4, help="frames between blended windows (default 4, the paper's)")
    parser.add_argument(
        "--notch", type=float, default=wb.Engine.NOTCH, help=f"the notch's pole (default {wb.Engine.NOTCH}, the engine's)"
    )
    parser.add_argument(
        "--glide", type=float, default=wb.Engine.GLIDE, help=f"the glide's pole (default {wb.Engine.GLIDE}, the engine's)"
    )
    parser.add_argument("--align", type=float, default=ALIGN_SHARES[0], help=f"the alignment's share (default {ALIGN_SHARES[0]})")
    args = parser.parse_args()
    for path in args.model or [None]:
        model = wb.load_model(path) if path else wb.load_model()
        print(
            f"model {model.path}, hop {args.hop}; each stream with the blend alone, then with the notch at pole {args.notch},"
            f" then with the notch and the glide at pole {args.glide}, then with these and the alignment at {args.align}"
        )
        for motion in judged_clips([wb.load_motion(s) for s in model.card["train_config"]["sources"]]):
            recorded = np.resize(motion.positions(), (args.frames,) + motion.positions().shape[1:])  # looped
            acc_rec, band_rec = acceleration(recorded), hop_band_share(recorded, args.hop)
            ratios = {}
            for control, pose in CONTROLS:
                line = f"  {motion.source:<22} {control:<12} {'' if pose is None else f'{pose[0]} {pose[1]}':<30}"
                for label, notch, glide, align in (
                    ("blend", None, None, None),
                    ("notch", args.notch, None, None),
                    ("glide", args.notch, args.glide, None),
                    ("align", args.notch, args.glide, args.align),
                ):
                    generated = controlled_stream(model, motion, args.frames, control, pose, args.hop, notch, glide, align)
                    acc, band = acceleration(generated) / acc_rec, hop_band_share(generated, args.hop) / band_rec
                    if pose is not None:  # a control's poses, summed up below
                        ratios.setdefault((control, label), []).append((acc, band))
                    line += f"  {label}: acceleration {acc:5.2f}x, hop band {band:5.1f}x"
                if control == "plain":  # as the engine plays it
                    line += (
                        f"  below {MOVEMENT_HZ:.0f} Hz: acceleration {acceleration(below(generated)) / acceleration(below(recorded)):5.2f}x"
                        f" (the recording keeps {acceleration(below(recorded)) / acc_rec:.2f} of its own there)"
                    )
                print(line, flush=True)
            for (control, label), values in ratios.items():
                acc, band = np.array(values).T
                print(
                    f"  {motion.source:<22} {control:<12} {label} over {len(acc)}: acceleration mean {acc.mean():.2f}x, max {acc.max():.2f}x;"
                    f" hop band mean {band.mean():.1f}x, max {band.max():.1f}x"
                )
        v, t = evaluate(model, split_windows(model, 1)), evaluate(model, split_windows(model, 0))
        print(
            f"  validation ({v['windows']} windows): {v['position_error_cm']:.2f} cm, {v['rotation_error_deg']:.1f} deg;"
            f" {latent_ranges(v)} (card: {model.card['metrics']['validation']['position_error_cm']:.2f} cm)"
        )
        print(
            f"  training ({t['windows']} windows): {t['position_error_cm']:.2f} cm, {t['rotation_error_deg']:.1f} deg; {latent_ranges(t)}"
        )
        rng = np.random.default_rng(0)
        slices = [means_outside(model, split_windows(model, 0, rng)) for _ in range(SLICES)]
        print(
            f"  latent means outside +-0.25 on {SLICES} stretches of the training part cut as the validation windows are"
            f" (each clip's validation length, at random places): median {np.median(slices):g}, {min(slices)} .. {max(slices)}"
        )
    print(
        "goals (#16): acceleration <= 1.15x plain, <= 1.5x with a control; hop band <= 2x; validation <= 3 cm, <= 5 deg;"
        " latent mean within +-0.25, std 0.6 .. 1.4"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
