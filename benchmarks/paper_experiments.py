"""The paper's experiments (its figures 2-5, its instrument study and its future work), run as it ran them.

    python benchmarks/paper_experiments.py [--model DIR] [--seconds S] [--out docs] [--tiny]

Every run plays each bundled dance clip's trained part (the first 85 %, never its held-out end) from
its start for S seconds, and is measured against the original mocap at the frames the playhead read
and against the stream without control at the same number of passes (`workbench.core.performance.perform`):

- Fig. 2: right shoulder at Euler (0, 0, -120), enc 1..10, int 0..enc.
- Fig. 3: the third Euler angle from 180 to -120 degrees at enc = int = 5; an unrealistic orientation
  against a recorded one for the int < enc pull-back.
- Fig. 4: right hand toward (-60, 0, 0) cm from the hip, png 2..20, sca -3..+3.
- Fig. 5: targets x in [-60, 60], y in [-120, 120], z = 0, png 20, sca 1; and the initial pose
  sequence varied (playhead ranges near and far from the target).
- Fig. 4-5 in two readings of the paper's axes: x as the dancer's forward or as its side.
- The instrument study: a simulated sensor path, discretised onto the filters, steers the right hand;
  a short excerpt against a long one.
- Future work: both methods at once on two joints, and two reaching joints.

Writes OUT/results.md (its part up to "# Stage-proof"; the rest is kept) and OUT/figures/; prints the
markdown. ``--tiny`` runs a small grid (the tests use it).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.signal import resample_poly

import workbench as wb
from workbench.core.instrument import BankConfig, Instrument, save_wav
from workbench.core.instrument.sensor_mapping import SensorMapping
from workbench.core.performance.perform import Orient, ReachTarget, perform
from workbench.core.quat import quat_angle, quat_from_euler, quat_mul, quat_to_euler
from workbench.core.training import TrainConfig, split_by_time

CLIPS = ("deepmimic:dance_a", "deepmimic:dance_b")
#: results.md from this heading on comes from the soak, the fuzzer and the other benchmarks, and is kept
STAGE_HEADING = "# Stage-proof"
SHOULDER, HAND = "right_shoulder", "right_hand"
PAPER_EULER = (0.0, 0.0, -120.0)


@dataclass(frozen=True)
class Grid:
    """What to run: the paper's values (the default) or a small grid for the tests."""

    seconds: float = 4.0
    enc: tuple[int, ...] = tuple(range(1, 11))
    fig2_panels: tuple[tuple[int, int], ...] = ((1, 1), (5, 0), (5, 5), (10, 6), (10, 10))
    angles: tuple[int, ...] = tuple(range(180, -121, -30))
    pngs: tuple[int, ...] = (2, 5, 10, 15, 20)
    scas: tuple[float, ...] = (-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0)
    xs: tuple[int, ...] = (-60, -30, 0, 30, 60)
    ys: tuple[int, ...] = (-120, -60, 0, 60, 120)
    study_seconds: float = 8.0
    short_excerpt_s: float = 0.4


TINY = Grid(
    seconds=1.0,
    enc=(1, 2, 5),
    fig2_panels=((5, 0),),
    angles=(180, -120),
    pngs=(2, 20),
    scas=(-1.0, 0.0, 1.0),
    xs=(-60, 60),
    ys=(0, 120),
    study_seconds=1.0,
)

#: the two readings of the paper's target axes: (x, y, z) of the paper → our (x, y, z); +Y is up in both
READINGS = {
    "x forward": lambda x, y, z: (x, y, z),  # x is the dancer's forward (our +X), as our axes have it
    "x sideways": lambda x, y, z: (z, y, x),  # x is the picture's horizontal in a frontal view: the dancer's right (+Z)
}


class Runs:
    """Performances on the clips' trained parts, each the mean of its metrics over the clips; remembered,
    so that a table and a finding that need the same run share it."""

    def __init__(self, model, motions, seconds):
        self.model, self.motions, self.seconds = model, motions, seconds
        self.ranges = [split_by_time(m, model.config.seq_len, TrainConfig().val_fraction)[0] for m in motions]
        self._done: dict = {}

    def __call__(self, orient=None, reach=None, enc=1, ranges=None, clips=None) -> dict:
        key = (orient, reach, enc, ranges, clips)
        if key not in self._done:
            picked = range(len(self.motions)) if clips is None else clips
            results = [
                perform(self.model, self.motions[i], self.seconds, (ranges or self.ranges)[i], orient, reach, enc=enc)[1]
                for i in picked
            ]
            self._done[key] = {k: float(np.mean([r[k] for r in results])) for k, v in results[0].items() if isinstance(v, float)}
        return self._done[key]

    def motion(self, orient=None, reach=None, enc=1, clip=0):
        """The generated motion on one clip (for the panels)."""
        return perform(self.model, self.motions[clip], self.seconds, self.ranges[clip], orient, reach, enc=enc)[0]


# ---- the experiments: each returns the numbers its tables and findings are made of ----
def fig2(runs: Runs, grid: Grid) -> dict:
    """enc/int grid; the same passes with no joint held; and the deviation of each from the original mocap."""
    cells = {(enc, k): runs(Orient(SHOULDER, PAPER_EULER, enc, k)) for enc in grid.enc for k in range(enc + 1)}
    alone = {enc: runs(enc=enc) for enc in grid.enc}
    return {"cells": cells, "alone": alone}


def fig3(runs: Runs, grid: Grid) -> dict:
    """The third-angle sweep at enc = int = 5, and the pull-back of a recorded against an unrealistic
    orientation at enc 10 as int falls (the paper: the pull-back is strongest for an unrealistic one)."""
    sweep = {a: runs(Orient(SHOULDER, (0.0, 0.0, float(a)), 5, 5)) for a in grid.angles}
    motion = runs.motions[0]
    joint = motion.skeleton.index(SHOULDER)
    recorded = np.concatenate([m.rotations[:, joint] for m in runs.motions])
    # a recorded orientation: the one the shoulder holds at the frame farthest from its first frame
    realistic = recorded[int(np.argmax(quat_angle(recorded, recorded[0])))]
    candidates = {a: quat_from_euler((0.0, 0.0, float(a)), "XYZ") for a in range(180, -180, -30)}
    strangest = max(candidates, key=lambda a: quat_angle(recorded, candidates[a]).min())
    orientations = {"recorded": realistic, f"unrealistic (0, 0, {strangest})": candidates[strangest]}
    pull = {}
    for label, q in orientations.items():
        distance = float(np.degrees(quat_angle(recorded, q).min()))
        rows = {k: runs(Orient(SHOULDER, tuple(quat_to_euler(q, "XYZ")), 10, k)) for k in (0, 5, 9, 10)}
        pull[label] = {
            "nearest_recorded_deg": distance,
            **{
                k: {
                    "error": r["orientation_error_deg"],
                    "kept": 1 - r["orientation_error_deg"] / max(r["baseline_orientation_error_deg"], 1e-9),
                }
                for k, r in rows.items()
            },
        }
    return {"sweep": sweep, "pull": pull}


def fig4(runs: Runs, grid: Grid, reading: str) -> dict:
    target = READINGS[reading](-60.0, 0.0, 0.0)
    return {(png, sca): runs(reach=ReachTarget(HAND, target, png, sca, "paper")) for png in grid.pngs for sca in grid.scas}


def fig5(runs: Runs, grid: Grid, reading: str) -> dict:
    """The target grid, each target with how far it is from every recorded position of the hand."""
    hands = np.concatenate([m.positions()[:, m.skeleton.index(HAND)] for m in runs.motions])
    cells = {}
    for x in grid.xs:
        for y in grid.ys:
            target = READINGS[reading](float(x), float(y), 0.0)
            cells[(y, x)] = {
                **runs(reach=ReachTarget(HAND, target, 20, 1.0, "paper")),
                "recorded_cm": float(np.linalg.norm(hands - target, axis=-1).min()),
            }
    return cells


def initial_sequences(runs: Runs, reading: str, clip: int = 1) -> dict:
    """The same target from different initial pose sequences, on one clip (dance_b, the longer): the 16
    frames of its trained part where the hand is nearest the target and those where it is farthest (the
    playhead loops there). Two targets: figure 4's, and the hand's recorded position farthest from its mean."""
    (a, b), motion = runs.ranges[clip], runs.motions[clip]
    hand = motion.positions()[a:b, motion.skeleton.index(HAND)]
    recorded = hand[int(np.argmax(np.linalg.norm(hand - hand.mean(0), axis=-1)))]
    targets = {"figure 4's": np.array(READINGS[reading](-60.0, 0.0, 0.0)), "a recorded one": np.round(recorded, 1)}
    span = runs.model.config.seq_len * 2
    out = {}
    for name, target in targets.items():
        mean = np.array([np.linalg.norm(hand[s : s + span] - target, axis=-1).mean() for s in range(len(hand) - span + 1)])
        for label, start in (("near", a + int(mean.argmin())), ("far", a + int(mean.argmax()))):
            ranges = tuple((start, start + span) if i == clip else r for i, r in enumerate(runs.ranges))
            for sca in (0.0, 1.0):
                reach = ReachTarget(HAND, tuple(float(v) for v in target), 20, sca, "paper")
                out[(name, label, sca)] = {
                    **runs(reach=reach, ranges=ranges, clips=(clip,)),
                    "target": reach.target,
                    "range": ranges[clip],
                }
    return out


def future_work(runs: Runs) -> dict:
    """Both methods at once on two joints, and two joints reaching, each beside its parts alone."""
    shoulder = Orient(SHOULDER, PAPER_EULER, 5, 5)
    left = ReachTarget("left_hand", (30.0, 40.0, -40.0), 20, 1.0, "paper")
    right = ReachTarget(HAND, (30.0, 40.0, 40.0), 20, 1.0, "paper")
    return {
        "orientation alone": runs(shoulder),
        "left hand reaching alone": runs(reach=left),
        "both methods at once": runs(shoulder, left),
        "right hand reaching alone": runs(reach=right),
        "both hands reaching": runs(reach=(right, left)),
    }


def sensor_path(frames: int, fps: float = 50.0) -> np.ndarray:
    """A simulated wearer's sensor (w, x, y, z, BNO055 axes): turning slowly about its up axis through
    the front half of the cylinder and back, while tilting up and down twice as fast."""
    t = np.arange(frames) / fps
    azimuth = np.radians(90.0 * np.sin(2 * np.pi * t / 8.0))
    elevation = np.radians(35.0 * np.sin(2 * np.pi * t / 4.0))
    yaw = np.stack([np.cos(-azimuth / 2), 0 * t, 0 * t, np.sin(-azimuth / 2)], axis=1)  # about Z (up); right is −Y
    pitch = np.stack([np.cos(-elevation / 2), 0 * t, np.sin(-elevation / 2), 0 * t], axis=1)  # about Y (left): nose up
    return quat_mul(yaw, pitch)


def instrument_study(model, motion, seconds: float, excerpt_s: float, fps: float = 50.0) -> dict:
    """The paper's set-up: the sensor's aim, discretised onto the filters, is the right hand's target;
    the instrument sounds where the dancer's hands and feet come near its filters. Played from a short
    excerpt of the recording and from its whole trained part, and without control for reference."""
    a, b = split_by_time(motion, model.config.seq_len, TrainConfig().val_fraction)[0]
    bank = BankConfig()
    mapping = SensorMapping(bank, discrete=True)
    frames = int(seconds * fps)
    aims = [mapping.aim(q) for q in sensor_path(frames, fps)]
    excerpts = {"short": (a, a + max(int(excerpt_s * fps), model.config.seq_len)), "long": (a, b)}
    out = {}
    for label, (start, stop) in [*excerpts.items(), ("no control", excerpts["long"])]:
        engine = wb.Engine(model, motion)
        engine.set_playhead(start=start, stop=stop)
        instrument = Instrument(motion.skeleton, bank)
        positions, targets, audio = [], [], []
        while len(positions) < frames:
            aim = aims[len(positions)]
            if label != "no control":
                engine.set_reach(HAND, aim.target, png=20, sca=1.0, method="paper")
            step = engine.step()
            audio.append(instrument.render(step.positions))
            positions.extend(step.positions)
            targets.extend([aim.filter] * len(step))
        events = list(instrument.exciter.events)
        out[label] = {
            "events": events,
            "targets": np.array(targets[:frames]),
            "audio": np.concatenate(audio),
            "range": (start, stop),
            **_strike_measures(events, np.array(targets), bank, fps),
        }
    return out


def _grid_distance(a, b, per_ring: int):
    """Steps between filters on the cylinder's grid: rings apart, or places around the ring (it closes)."""
    (ra, ka), (rb, kb) = divmod(np.asarray(a), per_ring), divmod(np.asarray(b), per_ring)
    around = np.abs(ka - kb) % per_ring
    return np.maximum(np.abs(ra - rb), np.minimum(around, per_ring - around))


def _strike_measures(events, targets, bank: BankConfig, fps: float) -> dict:
    samples_per_frame = bank.sample_rate / fps
    frames = np.array([int(e.sample // samples_per_frame) for e in events], dtype=int)
    filters = np.array([e.filter for e in events], dtype=int)
    by_hand = np.array([e.joint == HAND for e in events], dtype=bool)
    steps = _grid_distance(filters, targets[np.clip(frames, 0, len(targets) - 1)], bank.per_ring) if len(events) else np.zeros(0)
    struck = np.zeros((len(targets), bank.rings * bank.per_ring))
    struck[np.clip(frames, 0, len(targets) - 1), filters] = 1.0
    return {
        "strikes": len(events),
        "distinct": int(len(set(filters.tolist()))),
        "hand_at_target": float((steps[by_hand] <= 1).mean()) if by_hand.any() else 0.0,
        "others_far": float((steps[~by_hand] >= 3).mean()) if (~by_hand).any() else 0.0,
        "others_share": float((~by_hand).mean()) if len(events) else 0.0,
        "distant_by_others": float((~by_hand & (steps >= 3)).mean()) if len(events) else 0.0,
        **_periodicity(struck, fps),
    }


def _periodicity(struck: np.ndarray, fps: float, shortest_s: float = 0.2, longest_s: float = 3.0) -> dict:
    """How strongly the pattern of filters struck repeats: the largest autocorrelation of the strike
    matrix (frames × filters, each filter's series about its mean) at a lag from 0.2 to 3 s, and that lag."""
    x = struck - struck.mean(0)
    energy = float((x * x).sum())
    lags = range(int(shortest_s * fps), min(int(longest_s * fps), len(x) - 1))
    if energy == 0 or not len(lags):
        return {"periodicity": 0.0, "period_s": 0.0}
    r = [float((x[:-lag] * x[lag:]).sum()) / energy for lag in lags]
    best = int(np.argmax(r))
    return {"periodicity": r[best], "period_s": lags[best] / fps}


# ---- the findings: the paper's sentence, the verdict, the numbers ----
def verdict(both: bool, either: bool) -> str:
    return "**confirmed**" if both else "**partly**" if either else "**not confirmed**"


def findings(r: dict) -> list[tuple[str, str, str]]:
    cells, alone = r["fig2"]["cells"], r["fig2"]["alone"]
    encs = sorted(alone)
    lo, mid, hi = encs[0], max(e for e in encs if e <= 5), encs[-1]
    out = []

    one, five = alone[lo]["plain_mocap_deviation_cm"], alone[mid]["plain_mocap_deviation_cm"]
    grows = {e: alone[e]["plain_mocap_deviation_cm"] for e in encs}
    out.append(
        (
            "Iterative autoencoding alone, without interaction, alters the original pose sequence only marginally (enc ≤ 5).",
            verdict(five <= 1.25 * one, five <= 2 * one),
            "deviation from the original mocap, no joint held: "
            + ", ".join(f"enc {e}: {v:.1f} cm" for e, v in grows.items())
            + f". Rule: confirmed if enc {mid} adds at most a quarter to what one pass changes ({one:.1f} cm), partly if at most doubles it.",
        )
    )

    body = {e: cells[(e, e)]["body_deviation_cm"] for e in encs}
    body_mocap = {e: cells[(e, e)]["mocap_body_deviation_cm"] for e in encs}
    rising = all(body[a] < body[b] for a, b in zip(encs, encs[1:]))
    out.append(
        (
            "The more iterations (enc = int), the more the rest of the body responds to the controlled joint.",
            verdict(rising, body[hi] > body[lo]),
            "the body without the controlled arm, against the same passes with no joint held: "
            + ", ".join(f"enc = int = {e}: {v:.1f} cm" for e, v in body.items())
            + "; against the original mocap: "
            + ", ".join(f"{e}: {v:.1f} cm" for e, v in body_mocap.items())
            + " (iteration drift included).",
        )
    )

    errors = {k: cells[(hi, k)]["orientation_error_deg"] for k in range(hi + 1)}
    kept = {k: 1 - errors[k] / cells[(hi, k)]["baseline_orientation_error_deg"] for k in range(hi)}
    pulled = all(v < 0.9 for v in kept.values())
    pull = r["fig3"]["pull"]
    labels = list(pull)
    stronger = all(pull[labels[1]][k]["kept"] < pull[labels[0]][k]["kept"] for k in (5, 9))
    out.append(
        (
            "With int < enc the free passes pull the joint back toward an orientation that fits the motion, "
            "particularly pronounced if the joint exhibits an unrealistic orientation.",
            verdict(pulled and stronger, pulled or stronger),
            f"orientation error at enc {hi}: "
            + ", ".join(f"int {k}: {errors[k]:.1f}°" for k in sorted({0, hi // 2, hi - 1, hi}))
            + f" (the output keeps at most {max(kept.values()):.0%} of the set change while a pass is free); share kept at enc 10, int 5 / 9: "
            + ", ".join(
                f"{lab} ({pull[lab]['nearest_recorded_deg']:.0f}° from any recorded orientation) {pull[lab][5]['kept']:.0%} / {pull[lab][9]['kept']:.0%}"
                for lab in labels
            )
            + ". Rule: pulled back if every int < enc keeps less than 90 %; more pronounced if the unrealistic orientation keeps less at int 5 and 9.",
        )
    )

    fig4 = r["fig4"]["x forward"]
    pngs = sorted({p for p, _ in fig4})
    plain = fig4[(pngs[-1], 0.0)]["baseline_distance_cm"]
    approach = all(fig4[(p, 1.0)]["target_distance_cm"] < fig4[(p, 1.0)]["baseline_distance_cm"] for p in pngs)
    retreat = all(fig4[(p, -1.0)]["target_distance_cm"] > fig4[(p, -1.0)]["baseline_distance_cm"] for p in pngs)
    out.append(
        (
            "Positive sca moves the joint toward the target, negative sca away from it.",
            verdict(approach and retreat, approach or retreat),
            f"right hand to (−60, 0, 0), x forward, png {pngs[-1]}: {fig4[(pngs[-1], 1.0)]['target_distance_cm']:.1f} cm at sca 1, "
            f"{plain:.1f} cm without control, {fig4[(pngs[-1], -1.0)]['target_distance_cm']:.1f} cm at sca −1; approach at every png: "
            f"{'yes' if approach else 'no'}, retreat at every png: {'yes' if retreat else 'no'}.",
        )
    )

    scas = sorted({s for _, s in fig4})
    realism = {s: fig4[(pngs[-1], s)]["nearest_pose_cm"] for s in scas}
    reference = fig4[(pngs[-1], 0.0)]["plain_nearest_pose_cm"]
    inside = all(realism[s] <= 1.5 * reference for s in scas if abs(s) <= 1)
    beyond = [s for s in scas if abs(s) > 1]
    outside = bool(beyond) and all(realism[s] > 1.5 * reference for s in beyond)
    out.append(
        (
            "Within sca ∈ [−1, 1] the motion remains realistic (and beyond it, it need not).",
            verdict(inside and outside, inside or outside),
            f"distance to the nearest recorded pose at png {pngs[-1]} (without control {reference:.1f} cm): "
            + ", ".join(f"sca {s:+g}: {v:.1f}" for s, v in realism.items())
            + "; joint orientations beyond the recorded range: "
            + ", ".join(f"{s:+g}: {fig4[(pngs[-1], s)]['range_violations']:.1%}" for s in scas)
            + ". Rule: realistic within 1.5× the stream without control.",
        )
    )

    small, large = fig4[(pngs[0], 1.0)], fig4[(pngs[-1], 1.0)]
    closer = small["target_distance_cm"] < large["target_distance_cm"]
    confined = small["body_deviation_cm"] > large["body_deviation_cm"]
    out.append(
        (
            f"A small png ({pngs[0]}) reaches closer but changes the whole body more; a large png ({pngs[-1]}) confines the change to the limb.",
            verdict(closer and confined, closer or confined),
            f"sca 1, png {pngs[0]}: hand {small['target_distance_cm']:.1f} cm from the target, arm moved {small['limb_deviation_cm']:.1f} cm, "
            f"rest of the body {small['body_deviation_cm']:.1f} cm; png {pngs[-1]}: {large['target_distance_cm']:.1f} cm, arm "
            f"{large['limb_deviation_cm']:.1f} cm, body {large['body_deviation_cm']:.1f} cm (each against the stream without control). "
            f"Closer at png {pngs[0]}: {'yes' if closer else 'no'}; the rest of the body moved less at png {pngs[-1]}: {'yes' if confined else 'no'}.",
        )
    )

    cells5 = r["fig5"]["x forward"]
    order = sorted(cells5, key=lambda k: cells5[k]["recorded_cm"])
    near, far = order[: len(order) // 2], order[len(order) - len(order) // 2 :]

    def ratio(keys):
        return float(np.mean([cells5[k]["body_deviation_cm"] / max(cells5[k]["limb_deviation_cm"], 1e-9) for k in keys]))

    body_near, body_far = ratio(near), ratio(far)
    whole_body_far = body_far > 1.1 * body_near
    starts = r["initial"]
    reached = {
        t: (starts[(t, "near", 1.0)]["target_distance_cm"], starts[(t, "far", 1.0)]["target_distance_cm"])
        for t in {t for t, _, _ in starts}
    }
    depends = any(f > 1.25 * n for n, f in reached.values())
    out.append(
        (
            "Near targets are reached by moving the limb, far ones by moving the whole body; whether a target is reached "
            "depends on the initial pose sequence.",
            verdict(whole_body_far and depends, whole_body_far or depends),
            f"rest of the body's change per cm of the arm's, x forward grid: the half of the targets nearest the recorded hand positions "
            f"{body_near:.2f}, the farther half {body_far:.2f}; hand to target with control from the initial sequence nearest it / "
            "farthest from it: "
            + ", ".join(f"{t}: {n:.1f} / {f:.1f} cm" for t, (n, f) in reached.items())
            + ". Rule: the whole body if the far half's ratio is over 1.1× the near half's; depends if from the far sequence "
            "the hand stays over 1.25× as far as from the near one, for either target.",
        )
    )
    return out


# ---- the page ----
def table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


def grid_table(values: dict, row_label, rows, col_label, cols, fmt="{:.1f}") -> str:
    header = [f"{row_label} \\ {col_label}"] + [str(c) for c in cols]
    return table(
        header, [[str(r)] + ["" if values.get((r, c)) is None else fmt.format(values[(r, c)]) for c in cols] for r in rows]
    )


def pick(cells: dict, key: str) -> dict:
    return {k: v[key] for k, v in cells.items()}


def stick_panel(path, poses, titles, skeleton, box=None, balls=None, view="front"):
    """One pose of each motion side by side, as the paper draws its panels: the original mocap first, then
    each controlled one with the red box along the controlled joint and the red ball at its target."""
    from workbench.core.motion.animation import draw_stick, pyplot

    plt = pyplot()
    balls = balls or [None] * len(poses)
    fig, axes = plt.subplots(1, len(poses), figsize=(2.0 * len(poses), 3.0), squeeze=False)
    for k, (ax, pose, title, ball) in enumerate(zip(axes[0], poses, titles, balls)):
        draw_stick(ax, pose, skeleton, mark=None, box=box if k else None, ball=ball, view=view)
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def strikes_figure(path, study: dict, bank: BankConfig, fps: float = 50.0):
    from workbench.core.motion.animation import pyplot

    plt = pyplot()
    labels = ["short", "long", "no control"]
    fig, axes = plt.subplots(len(labels), 1, figsize=(8, 6.5), sharex=True)
    colours = {"right_hand": "tab:red", "left_hand": "tab:blue", "right_foot": "tab:green", "left_foot": "tab:olive"}
    for ax, label in zip(axes, labels):
        s = study[label]
        t = np.arange(len(s["targets"])) / fps
        ax.plot(t, s["targets"], "-", color="0.75", lw=3, label="target filter (sensor)")
        for joint, colour in colours.items():
            e = [ev for ev in s["events"] if ev.joint == joint]
            ax.plot([ev.sample / bank.sample_rate for ev in e], [ev.filter for ev in e], "o", ms=3.5, color=colour, label=joint)
        ax.set_ylabel("filter (ring·10 + k)")
        ax.set_ylim(-2, bank.rings * bank.per_ring + 1)
        ax.set_title(
            f"{label}: frames {s['range'][0]}–{s['range'][1]}, {s['strikes']} strikes, periodicity {s['periodicity']:.2f}",
            fontsize=9,
        )
    axes[0].legend(fontsize=7, ncol=5, loc="upper right")
    axes[-1].set_xlabel("seconds")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run_all(model, motions, grid: Grid) -> dict:
    runs = Runs(model, motions, grid.seconds)
    r = {
        "fig2": fig2(runs, grid),
        "fig3": fig3(runs, grid),
        "fig4": {reading: fig4(runs, grid, reading) for reading in READINGS},
        "fig5": {reading: fig5(runs, grid, reading) for reading in READINGS},
        "initial": initial_sequences(runs, "x forward"),
        "future": future_work(runs),
    }
    r["study"] = instrument_study(model, motions[1], grid.study_seconds, grid.short_excerpt_s)
    r["runs"] = runs
    return r


def markdown(r: dict, grid: Grid, model_name: str, out: Path) -> str:
    runs: Runs = r["runs"]
    skel = runs.motions[0].skeleton
    figures = out / "figures"
    frame = 40
    original = runs.motions[0].positions()[frame % runs.ranges[0][1]]
    pose = lambda **kw: runs.motion(**kw).positions()[frame]  # noqa: E731
    md = [
        f"# The paper's experiments, measured\n\nModel `{model_name}`; clips {', '.join(CLIPS)}, each played from its start "
        f"for {grid.seconds:g} s over its trained part only (frames {', '.join(f'[{a}, {b})' for a, b in runs.ranges)}: the held-out "
        "ends, the material the model seldom saw, are left out, as the paper leaves out what seldom appears), figures the mean "
        "over both clips. Generated by `python benchmarks/paper_experiments.py`. Distances in cm relative to the root; angles in "
        "degrees. Each run is measured against the **original mocap** at the frames the playhead read and against the stream "
        "**without control** at the same number of passes (`workbench/core/performance/perform.py`); the controlled joint's **limb** (its "
        "arm) is measured apart from the rest of the **body**. Realism: the distance of each generated pose to its nearest recorded "
        "pose (root mean square over the points), and the share of joint orientations beyond the range the recording shows "
        "(bone lengths cannot break: forward kinematics keeps them).\n"
    ]

    cells, alone = r["fig2"]["cells"], r["fig2"]["alone"]
    encs, ints = list(grid.enc), list(range(max(grid.enc) + 1))
    md.append("## Figure 2 · Orientation control: enc / int (right shoulder at Euler (0, 0, −120))\n")
    md.append(
        "*int* is the number of passes in which the joint is overwritten (docs/design.md §4): int = 0 is iterative "
        "autoencoding alone, so its column equals the stream without control.\n"
    )
    md.append("Orientation error of the right shoulder (degrees, output against the set orientation):\n")
    md.append(grid_table(pick(cells, "orientation_error_deg"), "enc", encs, "int", ints))
    md.append("\nThe body without the right arm, moved from the stream without control at the same enc (cm):\n")
    md.append(grid_table(pick(cells, "body_deviation_cm"), "enc", encs, "int", ints))
    md.append("\nThe right arm, moved from the same (cm):\n")
    md.append(grid_table(pick(cells, "limb_deviation_cm"), "enc", encs, "int", ints))
    md.append("\nAgainst the original mocap instead, the right arm / the rest of the body (cm; iteration drift included):\n")
    md.append(
        grid_table(
            {k: f"{v['mocap_limb_deviation_cm']:.1f} / {v['mocap_body_deviation_cm']:.1f}" for k, v in cells.items()},
            "enc",
            encs,
            "int",
            ints,
            fmt="{}",
        )
    )
    md.append("\nNo joint held (iterative autoencoding alone), against the original mocap (cm):\n")
    md.append(
        table(
            ["enc"] + [str(e) for e in encs],
            [
                ["all points"] + [f"{alone[e]['plain_mocap_deviation_cm']:.1f}" for e in encs],
                ["nearest recorded pose"] + [f"{alone[e]['plain_nearest_pose_cm']:.1f}" for e in encs],
            ],
        )
        + "\n"
    )
    panels = [(e, k) for e, k in grid.fig2_panels if (e, k) in cells]
    stick_panel(
        figures / "enc_int.png",
        [original] + [pose(orient=Orient(SHOULDER, PAPER_EULER, e, k)) for e, k in panels],
        ["original mocap"] + [f"enc {e} int {k}" for e, k in panels],
        skel,
        box=SHOULDER,
    )
    md.append(
        "The panels: the original mocap, then the pairs the paper's text names (enc 5 int 0, enc 10 int 6) with the grid's "
        "corners (its figure itself was not available to compare); frame 40 of dance_a, the red box along the held upper arm.\n"
    )
    md.append(
        "![Figure 2: the original mocap, then enc/int panels; the red box is the controlled upper arm](figures/enc_int.png)\n"
    )

    sweep, pull = r["fig3"]["sweep"], r["fig3"]["pull"]
    md.append("## Figure 3 · Orientation control: the third Euler angle from 180° to −120° (enc = int = 5)\n")
    md.append(
        table(
            [
                "angle",
                "error (deg)",
                "without control (deg)",
                "arm moved (cm)",
                "body moved (cm)",
                "nearest recorded pose (cm)",
                "beyond recorded range",
            ],
            [
                [
                    a,
                    f"{m['orientation_error_deg']:.1f}",
                    f"{m['baseline_orientation_error_deg']:.1f}",
                    f"{m['limb_deviation_cm']:.1f}",
                    f"{m['body_deviation_cm']:.1f}",
                    f"{m['nearest_pose_cm']:.1f}",
                    f"{m['range_violations']:.1%}",
                ]
                for a, m in sweep.items()
            ],
        )
    )
    md.append(
        "\nThe pull-back as int falls below enc = 10, for an orientation the shoulder holds in the recording and for the one "
        "of the sweep's farthest from any it holds (the share of the set change the output keeps: 1 − error / error without control):\n"
    )
    ks = [k for k in pull[next(iter(pull))] if isinstance(k, int)]
    md.append(
        table(
            ["orientation", "from any recorded (deg)"] + [f"int {k}" for k in ks],
            [
                [lab, f"{p['nearest_recorded_deg']:.0f}"] + [f"{p[k]['kept']:.0%} ({p[k]['error']:.0f}°)" for k in ks]
                for lab, p in pull.items()
            ],
        )
        + "\n"
    )
    angles = [a for a in (180, 120, 60, 0, -60, -120) if a in sweep]
    stick_panel(
        figures / "euler_sweep.png",
        [original] + [pose(orient=Orient(SHOULDER, (0.0, 0.0, float(a)), 5, 5)) for a in angles],
        ["original mocap"] + [f"third angle {a}°" for a in angles],
        skel,
        box=SHOULDER,
    )
    md.append("\n![Figure 3: the original mocap, then the sweep](figures/euler_sweep.png)\n")

    md.append("## Figures 4 and 5 · Position control, and which axes the paper's targets use\n")
    md.append(
        "The paper gives its targets relative to the hip — (−60, 0, 0) for figure 4, x ±60 and y ±120 for figure 5 — without "
        "naming its axes, and its figures were not available to this project to read them from. y spans twice x, which fits a "
        "vertical axis (the hand ranges from about −90 cm to +110 cm around the pelvis) and the +Y-up convention every mocap "
        "exporter here uses, so y is read as up. x is either the dancer's **forward** (our +X, the DeepMimic clips' own axis: "
        "(−60, 0, 0) lies behind the pelvis) or its **side** (the horizontal of a frontal view, our +Z, the dancer's right: "
        "(−60, 0, 0) lies to its left): both readings are run.\n"
    )
    for reading, cells4 in r["fig4"].items():
        pngs, scas = sorted({p for p, _ in cells4}), sorted({s for _, s in cells4})
        plain = cells4[(pngs[0], 0.0)]["baseline_distance_cm"]
        md.append(f"### Figure 4, {reading}: right hand toward (−60, 0, 0), png × sca\n")
        md.append(f"Distance of the right hand to the target (cm; without control {plain:.1f}):\n")
        md.append(grid_table(pick(cells4, "target_distance_cm"), "png", pngs, "sca", scas))
        md.append("\nThe right arm / the rest of the body moved from the stream without control (cm):\n")
        md.append(
            grid_table(
                {k: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f}" for k, v in cells4.items()},
                "png",
                pngs,
                "sca",
                scas,
                fmt="{}",
            )
        )
        md.append("\nRealism: distance to the nearest recorded pose (cm) / joint orientations beyond the recorded range:\n")
        md.append(
            grid_table(
                {k: f"{v['nearest_pose_cm']:.1f} / {v['range_violations']:.0%}" for k, v in cells4.items()},
                "png",
                pngs,
                "sca",
                scas,
                fmt="{}",
            )
        )
        md.append("")
    target = READINGS["x forward"](-60.0, 0.0, 0.0)
    settings = [(2, 1.0), (20, 1.0), (20, -1.0), (20, 3.0)]
    stick_panel(
        figures / "png_sca.png",
        [original] + [pose(reach=ReachTarget(HAND, target, p, s, "paper")) for p, s in settings],
        ["original mocap"] + [f"png {p} sca {s:+g}" for p, s in settings],
        skel,
        box="right_elbow",
        balls=[None] + [target] * len(settings),
        view="side",
    )
    md.append(
        "![Figure 4, x forward, seen from the side: the red ball is the target, the red box the reaching forearm](figures/png_sca.png)\n"
    )

    for reading, cells5 in r["fig5"].items():
        xs, ys = sorted({x for _, x in cells5}), sorted({y for y, _ in cells5})
        md.append(f"### Figure 5, {reading}: target grid (png 20, sca 1, z = 0)\n")
        md.append("Distance of the right hand to the target with control / without (cm):\n")
        md.append(
            grid_table(
                {k: f"{v['target_distance_cm']:.1f} / {v['baseline_distance_cm']:.1f}" for k, v in cells5.items()},
                "y",
                ys,
                "x",
                xs,
                fmt="{}",
            )
        )
        md.append(
            "\nThe arm / the rest of the body moved (cm), and the target's distance from every recorded hand position (cm):\n"
        )
        md.append(
            grid_table(
                {
                    k: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f} ({v['recorded_cm']:.0f})"
                    for k, v in cells5.items()
                },
                "y",
                ys,
                "x",
                xs,
                fmt="{}",
            )
        )
        md.append("")
    corners = [(-60, 120), (60, 120), (-60, -120), (60, -120)]
    for reading, view in (("x forward", "side"), ("x sideways", "front")):
        targets = [READINGS[reading](float(x), float(y), 0.0) for x, y in corners]
        stick_panel(
            figures / f"targets_{reading.split()[1]}.png",
            [original] + [pose(reach=ReachTarget(HAND, t, 20, 1.0, "paper")) for t in targets],
            ["original mocap"] + [f"target x {x} y {y}" for x, y in corners],
            skel,
            box="right_elbow",
            balls=[None] + targets,
            view=view,
        )
        md.append(f"![Figure 5, {reading}, seen from the {view}](figures/targets_{reading.split()[1]}.png)\n")

    starts = r["initial"]
    md.append("### The initial pose sequence\n")
    md.append(
        "The same target (x forward, png 20, sca 1) from two initial pose sequences of 16 frames of dance_b, where the "
        "playhead then loops: where the hand is nearest the target in the recording and where it is farthest.\n"
    )
    md.append(
        table(
            [
                "target",
                "initial sequence (frames)",
                "hand to target, with control (cm)",
                "without (cm)",
                "arm / body moved (cm)",
                "nearest recorded pose (cm)",
            ],
            [
                [
                    f"{t} {starts[(t, lab, 1.0)]['target']}",
                    f"{lab}: {starts[(t, lab, 1.0)]['range'][0]}–{starts[(t, lab, 1.0)]['range'][1]}",
                    f"{starts[(t, lab, 1.0)]['target_distance_cm']:.1f}",
                    f"{starts[(t, lab, 0.0)]['target_distance_cm']:.1f}",
                    f"{starts[(t, lab, 1.0)]['limb_deviation_cm']:.1f} / {starts[(t, lab, 1.0)]['body_deviation_cm']:.1f}",
                    f"{starts[(t, lab, 1.0)]['nearest_pose_cm']:.1f}",
                ]
                for t, lab, sca in starts
                if sca == 1.0
            ],
        )
    )
    md.append("\n## The paper's findings\n")
    md.append("The paper's statements are paraphrased; each verdict follows the rule stated beside its numbers.\n")
    for k, (sentence, v, numbers) in enumerate(findings(r), start=1):
        md.append(f"{k}. *{sentence}* {v}: {numbers}")

    study = r["study"]
    bank = BankConfig()
    md.append("\n## The instrument study\n")
    md.append(
        f"The paper's set-up: the wearable sensor's orientation, in cylindrical coordinates, is discretised onto the 10 × 10 "
        f"filters and gives the right hand's target (png 20, sca 1); the hands and feet strike the filters they come within "
        f"25 cm of. The sensor is simulated (`sensor_path`: turning through the front half of the cylinder and back in 8 s, "
        f"tilting ±35° every 4 s); dance_b plays for {grid.study_seconds:g} s from a short excerpt (frames "
        f"{study['short']['range'][0]}–{study['short']['range'][1]}) and from its whole trained part, and without control for "
        "reference. *Periodicity* is the largest autocorrelation of the strike pattern (frames × filters) at a lag of 0.2–3 s; "
        "*at the target*: the right hand's strikes on the target filter or one next to it; *far*: the other joints' strikes "
        "three or more filters from it.\n"
    )
    md.append(
        table(
            [
                "input",
                "strikes",
                "distinct filters",
                "periodicity (lag)",
                "right hand at the target",
                "other joints' share",
                "other joints far from the target",
                "of all strikes",
            ],
            [
                [
                    lab,
                    s["strikes"],
                    s["distinct"],
                    f"{s['periodicity']:.2f} ({s['period_s']:.2f} s)",
                    f"{s['hand_at_target']:.0%}",
                    f"{s['others_share']:.0%}",
                    f"{s['others_far']:.0%}",
                    f"{s['distant_by_others']:.0%}",
                ]
                for lab, s in study.items()
            ],
        )
    )
    short, long_, plain = study["short"], study["long"], study["no control"]
    periodic = short["periodicity"] > long_["periodicity"]
    often = short["hand_at_target"] >= 1.5 * plain["hand_at_target"]
    occasionally = 0 < short["distant_by_others"] <= 1 / 3
    md.append(
        f"\n*A short excerpt gives partly periodic motion and recurring melodic patterns*: {verdict(periodic, periodic)} "
        f"(periodicity {short['periodicity']:.2f} from the short excerpt against {long_['periodicity']:.2f} from the long one with "
        f"the same control; without control the long excerpt repeats at its own loop, {plain['periodicity']:.2f} at "
        f"{plain['period_s']:.2f} s).\n"
    )
    md.append(
        f"*The controlled joint often strikes the filter at its target; other joints occasionally strike distant filters*: "
        f"{verdict(often and occasionally, often or occasionally)} (the right hand strikes at or next to the target filter in "
        f"{short['hand_at_target']:.0%} of its strikes, {plain['hand_at_target']:.0%} without control; strikes by other joints three "
        f"or more filters from the target are {short['distant_by_others']:.0%} of all strikes. Rule: often if at least 1.5× the "
        "rate without control; occasionally if at most a third of all strikes.)\n"
    )
    strikes_figure(figures / "instrument_study.png", study, bank)
    audio = study["short"]["audio"][: 6 * bank.sample_rate]
    save_wav(resample_poly(audio, 1, 2, axis=0), figures / "instrument_study.wav", bank.sample_rate // 2)
    md.append(
        "![Strikes over time: the filter struck, by joint, with the sensor's target filter in grey](figures/instrument_study.png)\n"
    )
    md.append(
        "Listen: [instrument_study.wav](figures/instrument_study.wav) (the first 6 s from the short excerpt; notebook 07 plays it).\n"
    )

    fw = r["future"]
    md.append("## Future work, measured\n")
    md.append(
        "The paper proposes both methods at once and several reaching joints. Right shoulder at (0, 0, −120), enc = int = 5; "
        "left hand toward (30, 40, −40); right hand toward (30, 40, 40) (x forward); png 20, sca 1.\n"
    )
    md.append(
        table(
            [
                "controls",
                "orientation error (deg)",
                "hand to target (cm)",
                "without control (cm)",
                "controlled limbs / body moved (cm)",
                "nearest recorded pose (cm)",
                "beyond recorded range",
            ],
            [
                [
                    lab,
                    f"{m['orientation_error_deg']:.1f}" if "orientation_error_deg" in m else "",
                    f"{m['target_distance_cm']:.1f}" if "target_distance_cm" in m else "",
                    f"{m['baseline_distance_cm']:.1f}" if "baseline_distance_cm" in m else "",
                    f"{m['limb_deviation_cm']:.1f} / {m['body_deviation_cm']:.1f}",
                    f"{m['nearest_pose_cm']:.1f}",
                    f"{m['range_violations']:.1%}",
                ]
                for lab, m in fw.items()
            ],
        )
    )
    return "\n".join(md) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=None)
    parser.add_argument("--seconds", type=float, default=None)
    parser.add_argument("--out", default="docs")
    parser.add_argument("--tiny", action="store_true", help="a small grid, for the tests")
    args = parser.parse_args(argv)
    grid = TINY if args.tiny else Grid()
    if args.seconds is not None:
        grid = replace(grid, seconds=args.seconds)
    model = wb.load_model(args.model)
    motions = [wb.load_motion(c) for c in CLIPS]
    out = Path(args.out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    results = run_all(model, motions, grid)
    name = "models/" + model.path.name if model.path.parent.name == "models" else str(model.path)
    text = markdown(results, grid, name, out)
    previous = (out / "results.md").read_text() if (out / "results.md").is_file() else ""
    kept = previous[previous.index(STAGE_HEADING) :] if STAGE_HEADING in previous else ""
    (out / "results.md").write_text(text + ("\n" + kept if kept else ""))
    print(text)
    return results


if __name__ == "__main__":
    main()
