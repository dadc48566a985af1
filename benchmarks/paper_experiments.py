"""The paper's experiments (its figures 2-6, its instrument study and its future work), run as it ran them.

    python benchmarks/paper_experiments.py [--model DIR] [--seconds S] [--out docs] [--tiny]

Every experiment runs twice: with **the paper's method alone** (the engine's notch, glide and alignment
off: `PAPER_ALONE`) and with **the workbench's defaults**. Every run plays each bundled dance clip's trained
part (the first 85 %, never its held-out end) from its start for S seconds, and is measured against the
original mocap at the frames the playhead read and against the stream without control at the same number
of passes, in the same mode (`workbench.core.performance.perform`):

- Fig. 2: right shoulder at Euler (0, 0, -120), enc 1..10, int 0..enc.
- Fig. 3: the third Euler angle from 180 to -120 degrees at enc = int = 5, in three readings of the Euler
  angles; an unrealistic orientation against a recorded one for the int < enc pull-back.
- Fig. 4: right hand toward (-60, 0, 0) cm from the hip, png 2..20, sca -3..+3.
- Fig. 5: targets x in [-60, 60], y in [-120, 120], z = 0, png 20, sca 1; targets that can easily be
  reached (10-20 cm from a recorded position of the hand); and the initial pose sequence varied (five
  playhead ranges spread by the hand's distance to each of three targets).
- Fig. 4-5 in two readings of the paper's axes: x as the dancer's forward or as its side.
- The instrument study: a simulated sensor path, discretised onto the filters, steers the right hand;
  a short excerpt against a long one. (Fig. 6, stills of the view, is `benchmarks/view_figures.py`'s.)
- Future work: both methods at once on two joints, and two reaching joints.

The figures' panels are the paper's captions' (`CAPTIONS`), drawn from the paper's method alone. Writes
OUT/results.md (its part up to "# Stage-proof"; the rest is kept), OUT/results.json (the verdicts, which
notebook 07 reads) and OUT/figures/; prints the markdown. ``--tiny`` runs a small grid (the tests use it).
"""

from __future__ import annotations

import argparse
import json
import re
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.signal import resample_poly
from scipy.spatial import cKDTree

import workbench as wb
from workbench.core.instrument import BankConfig, Instrument, save_wav
from workbench.core.instrument.sensor_mapping import SensorMapping
from workbench.core.performance.perform import PAPER_ALONE, Orient, ReachTarget, perform
from workbench.core.quat import quat_angle, quat_from_euler, quat_mul, quat_to_euler
from workbench.core.training import TrainConfig, split_by_time

CLIPS = ("deepmimic:dance_a", "deepmimic:dance_b")
#: results.md from this heading on comes from the soak, the fuzzer and the other benchmarks, and is kept
STAGE_HEADING = "# Stage-proof"
SHOULDER, HAND = "right_shoulder", "right_hand"
PAPER_EULER = (0.0, 0.0, -120.0)

#: every experiment in two modes: the engine as the paper describes it, and as the workbench plays by default
MODES = {"paper": PAPER_ALONE, "defaults": {}}
MODE_NAMES = {
    "paper": "the paper's method alone",
    "defaults": "the workbench's defaults (the notch, the glide, the model's alignment)",
}

#: the panels of the paper's figures, from left to right, as its captions list them (drawn in this order)
CAPTIONS = {
    "enc_int.png": "original mocap, enc 1 int 1, enc 5 int 0, enc 5 int 3, enc 5 int 5, enc 10 int 6, enc 10 int 10",
    "euler_sweep.png": "original mocap, 180.0°, 120.0°, 60.0°, 0.0°, -60.0°, -120.0°",
    "png_sca.png": "original mocap, png 20 sca 0.5, png 2 sca 0.5, png 20 sca 1.0, png 2 sca 1.0, png 20 sca -1.0, png 2 sca -1.0",
    "targets": "original mocap, x60.0 y120.0, x60.0 y0.0, x60.0 y-120.0, x-60.0 y120.0, x-60.0 y0.0, x-60.0 y-120.0",
}


def caption_panels(figure: str) -> list[tuple[float, ...]]:
    """The numbers of each panel after the original mocap in ``figure``'s caption: (enc, int), (angle,),
    (png, sca) or (x, y)."""
    return [tuple(float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", item)) for item in CAPTIONS[figure].split(", ")[1:]]


#: the Euler readings of figure 3's sweep (0, 0, angle): intrinsic and extrinsic agree when one angle is set,
#: and the clips' rest pose holds no rotation, so the readings differ only in the axis the third angle turns about
EULER_READINGS = {
    "XYZ": "about the parent frame's Z (the workbench's reading)",
    "ZYX": "about X (yaw, pitch, roll)",
    "ZXY": "about Y (Zrotation Xrotation Yrotation, an order BVH exporters write)",
}


@dataclass(frozen=True)
class Grid:
    """What to run: the paper's values (the default) or a small grid for the tests."""

    seconds: float = 4.0
    enc: tuple[int, ...] = tuple(range(1, 11))
    angles: tuple[int, ...] = tuple(range(180, -121, -30))
    pngs: tuple[int, ...] = (2, 5, 10, 15, 20)
    scas: tuple[float, ...] = (-3.0, -2.0, -1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 2.0, 3.0)
    xs: tuple[int, ...] = (-60, -30, 0, 30, 60)
    ys: tuple[int, ...] = (-120, -60, 0, 60, 120)
    easy_targets: int = 8
    initial_ranges: int = 5
    study_seconds: float = 8.0
    short_excerpt_s: float = 0.4


TINY = Grid(
    seconds=1.0,
    enc=(1, 2, 5),
    angles=(180, -120),
    pngs=(2, 20),
    scas=(-1.0, -0.5, 0.0, 0.5, 1.0),
    xs=(-60, 60),
    ys=(0, 120),
    easy_targets=2,
    initial_ranges=3,
    study_seconds=1.0,
)

#: the two readings of the paper's target axes: (x, y, z) of the paper → our (x, y, z); +Y is up in both
READINGS = {
    "x forward": lambda x, y, z: (x, y, z),  # x is the dancer's forward (our +X), as our axes have it
    "x sideways": lambda x, y, z: (z, y, x),  # x is the picture's horizontal in a frontal view: the dancer's right (+Z)
}


class Runs:
    """Performances on the clips' trained parts in one mode (the engine's ``additions``), each the mean of
    its metrics over the clips; remembered, so that a table and a finding that need the same run share it."""

    def __init__(self, model, motions, seconds, additions: dict):
        self.model, self.motions, self.seconds, self.additions = model, motions, seconds, additions
        self.ranges = [split_by_time(m, model.config.seq_len, TrainConfig().val_fraction)[0] for m in motions]
        self._done: dict = {}

    def __call__(self, orient=None, reach=None, enc=1, ranges=None, clips=None) -> dict:
        key = (orient, reach, enc, ranges, clips)
        if key not in self._done:
            picked = range(len(self.motions)) if clips is None else clips
            results = [
                perform(
                    self.model,
                    self.motions[i],
                    self.seconds,
                    (ranges or self.ranges)[i],
                    orient,
                    reach,
                    enc=enc,
                    additions=self.additions,
                )[1]
                for i in picked
            ]
            self._done[key] = {k: float(np.mean([r[k] for r in results])) for k, v in results[0].items() if isinstance(v, float)}
        return self._done[key]

    def motion(self, orient=None, reach=None, enc=1, clip=0):
        """The generated motion on one clip (for the panels)."""
        return perform(
            self.model, self.motions[clip], self.seconds, self.ranges[clip], orient, reach, enc=enc, additions=self.additions
        )[0]

    def hands(self) -> np.ndarray:
        """Every recorded position of the right hand in the clips' trained parts."""
        return np.concatenate([m.positions()[a:b, m.skeleton.index(HAND)] for m, (a, b) in zip(self.motions, self.ranges)])


def body_share(m: dict) -> float:
    """How much of a run's deviation lies in the rest of the body: body / (body + the controlled limb)."""
    return m["body_deviation_cm"] / max(m["body_deviation_cm"] + m["limb_deviation_cm"], 1e-9)


# ---- the experiments: each returns the numbers its tables and findings are made of ----
def fig2(runs: Runs, grid: Grid) -> dict:
    """enc/int grid; the same passes with no joint held; and the deviation of each from the original mocap."""
    cells = {(enc, k): runs(Orient(SHOULDER, PAPER_EULER, enc, k)) for enc in grid.enc for k in range(enc + 1)}
    alone = {enc: runs(enc=enc) for enc in grid.enc}
    return {"cells": cells, "alone": alone}


def fig3(runs: Runs, grid: Grid) -> dict:
    """The third-angle sweep at enc = int = 5 in each Euler reading (the figure's six angles in the other
    readings), and the pull-back of a recorded against an unrealistic orientation at enc 10 as int falls (the
    paper: the pull-back is strongest for an unrealistic one)."""
    shown = [int(a) for (a,) in caption_panels("euler_sweep.png")]
    sweep = {
        order: {
            a: runs(Orient(SHOULDER, (0.0, 0.0, float(a)), 5, 5, order))
            for a in (sorted({*grid.angles, *shown}, reverse=True) if order == "XYZ" else shown)
        }
        for order in EULER_READINGS
    }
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
    hands = runs.hands()
    cells = {}
    for x in grid.xs:
        for y in grid.ys:
            target = READINGS[reading](float(x), float(y), 0.0)
            cells[(y, x)] = {
                **runs(reach=ReachTarget(HAND, target, 20, 1.0, "paper")),
                "recorded_cm": float(np.linalg.norm(hands - target, axis=-1).min()),
            }
    return cells


def easy_targets(runs: Runs, count: int, near=(10.0, 20.0), seed: int = 0) -> list[tuple[float, float, float]]:
    """``count`` targets that can easily be reached: each ``near`` cm (10 to 20) from the nearest recorded
    position of the hand, drawn at random about recorded positions."""
    hands = runs.hands()
    tree, rng, found = cKDTree(hands), np.random.default_rng(seed), []
    while len(found) < count:
        direction = rng.normal(size=3)
        point = hands[rng.integers(len(hands))] + direction / np.linalg.norm(direction) * rng.uniform(*near)
        point = np.round(point, 1)
        if near[0] <= tree.query(point)[0] <= near[1]:
            found.append(tuple(float(v) for v in point))
    return found


def easy_reaches(runs: Runs, targets) -> dict:
    """Figure 4's two pngs at sca 1 toward each target that can easily be reached."""
    return {(png, t): runs(reach=ReachTarget(HAND, t, png, 1.0, "paper")) for png in (2, 20) for t in targets}


def initial_sequences(runs: Runs, targets: dict, count: int, clip: int = 1) -> dict:
    """Each target from ``count`` initial pose sequences of one clip (dance_b, the longer): spans of twice
    the window in its trained part, spread from where the recorded hand is nearest the target to where it is
    farthest (the playhead loops there); with the hand's mean distance to the target in the recording there."""
    (a, b), motion = runs.ranges[clip], runs.motions[clip]
    hand = motion.positions()[a:b, motion.skeleton.index(HAND)]
    span = runs.model.config.seq_len * 2
    out = {}
    for name, target in targets.items():
        target = np.asarray(target, dtype=np.float64)
        mean = np.array([np.linalg.norm(hand[s : s + span] - target, axis=-1).mean() for s in range(len(hand) - span + 1)])
        order = np.argsort(mean)
        for rank in np.linspace(0, len(order) - 1, count).round().astype(int):
            start = a + int(order[rank])
            ranges = tuple((start, start + span) if i == clip else r for i, r in enumerate(runs.ranges))
            reach = ReachTarget(HAND, tuple(float(v) for v in target), 20, 1.0, "paper")
            out[(name, start)] = {
                **runs(reach=reach, ranges=ranges, clips=(clip,)),
                "target": reach.target,
                "range": ranges[clip],
                "initial_cm": float(mean[start - a]),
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


def instrument_study(model, motion, seconds: float, excerpt_s: float, additions: dict, fps: float = 50.0) -> dict:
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
        engine = wb.Engine(model, motion, **additions)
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
        "hand_strikes": int(by_hand.sum()),
        "hand_at_target_count": int((steps[by_hand] <= 1).sum()),
        "distant_by_others_count": int((~by_hand & (steps >= 3)).sum()),
        "recurring_trigrams": recurring_ngrams(filters),
        "hand_at_target": float((steps[by_hand] <= 1).mean()) if by_hand.any() else 0.0,
        "others_far": float((steps[~by_hand] >= 3).mean()) if (~by_hand).any() else 0.0,
        "others_share": float((~by_hand).mean()) if len(events) else 0.0,
        "distant_by_others": float((~by_hand & (steps >= 3)).mean()) if len(events) else 0.0,
        **_periodicity(struck, fps),
    }


def recurring_ngrams(filters, n: int = 3) -> float:
    """The melodic side of the strikes: the share of the n-grams of filters struck (in the order struck, each
    filter its own pitch; one struck again at once counted once) that occur more than once."""
    melody = [f for k, f in enumerate(filters) if k == 0 or f != filters[k - 1]]
    grams = Counter(tuple(melody[k : k + n]) for k in range(len(melody) - n + 1))
    total = sum(grams.values())
    return sum(c for c in grams.values() if c > 1) / total if total else 0.0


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
    return "confirmed" if both else "partly" if either else "not confirmed"


def signed(v: float) -> str:
    return f"{v:+g}".replace("-", "−") if v else "0"


def findings(r: dict) -> list[tuple[str, str, str, str]]:
    """Each of the paper's findings in one mode's results: its number, the paper's sentence (paraphrased),
    the verdict by the rule stated with the numbers, and the numbers."""
    cells, alone = r["fig2"]["cells"], r["fig2"]["alone"]
    encs = sorted(alone)
    lo, mid, hi = encs[0], max(e for e in encs if e <= 5), encs[-1]
    out = []

    one, five = alone[lo]["plain_mocap_deviation_cm"], alone[mid]["plain_mocap_deviation_cm"]
    grows = {e: alone[e]["plain_mocap_deviation_cm"] for e in encs}
    out.append(
        (
            "1",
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
            "2",
            "The more iterations (enc = int), the more the rest of the body responds to the controlled joint.",
            verdict(rising, body[hi] > body[lo]),
            "the body without the controlled arm, against the same passes with no joint held: "
            + ", ".join(f"enc = int = {e}: {v:.1f} cm" for e, v in body.items())
            + "; against the original mocap: "
            + ", ".join(f"{e}: {v:.1f} cm" for e, v in body_mocap.items())
            + f" (iteration drift included). Rule: confirmed if it rises with every step of enc, partly if enc {hi} moves it more than enc {lo}.",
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
            "3",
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
    pngs, scas = sorted({p for p, _ in fig4}), sorted({s for _, s in fig4})
    plain = fig4[(pngs[-1], 0.0)]["baseline_distance_cm"]
    approach = all(fig4[(p, 1.0)]["target_distance_cm"] < fig4[(p, 1.0)]["baseline_distance_cm"] for p in pngs)
    retreat = all(fig4[(p, -1.0)]["target_distance_cm"] > fig4[(p, -1.0)]["baseline_distance_cm"] for p in pngs)
    out.append(
        (
            "4",
            "Positive sca moves the joint toward the target, negative sca away from it.",
            verdict(approach and retreat, approach or retreat),
            f"right hand to (−60, 0, 0), x forward, png {pngs[-1]}: {fig4[(pngs[-1], 1.0)]['target_distance_cm']:.1f} cm at sca 1, "
            f"{plain:.1f} cm without control, {fig4[(pngs[-1], -1.0)]['target_distance_cm']:.1f} cm at sca −1; approach at every png: "
            f"{'yes' if approach else 'no'}, retreat at every png: {'yes' if retreat else 'no'}.",
        )
    )

    def effect(p, s):  # how far the hand went the way sca sends it: toward the target for sca > 0, away for sca < 0
        m = fig4[(p, s)]
        return (m["baseline_distance_cm"] - m["target_distance_cm"]) * np.sign(s)

    sides = {(p, side): [s for s in scas if s * side > 0] for p in (pngs[0], pngs[-1]) for side in (1, -1)}
    sides = {k: sorted(v, key=abs) for k, v in sides.items() if len(v) > 1}
    growing = {k: all(effect(k[0], a) < effect(k[0], b) for a, b in zip(v, v[1:])) for k, v in sides.items()}
    ends = {k: effect(k[0], v[-1]) > effect(k[0], v[0]) for k, v in sides.items()}
    out.append(
        (
            "4b",
            "Larger absolute values of sca lead to stronger effects.",
            verdict(all(growing.values()), all(ends.values())),
            "how far the hand went toward the target (sca > 0) or away from it (sca < 0), against the stream without control, "
            "x forward: "
            + "; ".join(
                f"png {p}: "
                + ", ".join(f"sca {signed(s)}: {effect(p, s):.1f} cm" for s in sorted(scas, key=lambda s: (s < 0, abs(s))) if s)
                for p in (pngs[0], pngs[-1])
            )
            + f". Rule: confirmed if the effect grows with every step of |sca| on both sides at png {pngs[0]} and {pngs[-1]}, "
            "partly if the largest |sca| moves it more than the smallest on every side.",
        )
    )

    reference = fig4[(pngs[-1], 0.0)]["plain_nearest_pose_cm"]
    limit = 1.5 * reference
    holds = {(p, s): fig4[(p, s)]["nearest_pose_cm"] <= limit for p in (pngs[0], pngs[-1]) for s in (-1.0, 1.0)}

    def holds_up_to(p, side):  # the largest |sca| ≤ 1 up to which the rule holds at every grid step
        last = 0.0
        for s in sorted((s for s in scas if 0 < s * side <= 1), key=abs):
            if fig4[(p, s)]["nearest_pose_cm"] > limit:
                break
            last = s
        return last

    out.append(
        (
            "5",
            "As long as sca does not exceed ±1, the motions remain realistic.",
            verdict(all(holds.values()), any(holds.values())),
            f"distance to the nearest recorded pose (without control {reference:.1f} cm, so the rule's limit is {limit:.2f} cm), x forward: "
            + "; ".join(
                f"png {p}: " + ", ".join(f"sca {signed(s)}: {fig4[(p, s)]['nearest_pose_cm']:.2f}" for s in scas)
                for p in (pngs[0], pngs[-1])
            )
            + ". The rule holds from sca 0 up to "
            + ", ".join(f"{signed(holds_up_to(p, side))} at png {p}" for p in (pngs[0], pngs[-1]) for side in (1, -1))
            + f". Rule: realistic within 1.5× the stream without control, judged at sca = ±1 exactly at png {pngs[0]} and {pngs[-1]} "
            "(confirmed if all four hold, partly if some do); what happens beyond ±1 is not the paper's claim and is not judged.",
        )
    )

    easy = r["easy"]
    targets = sorted({t for _, t in easy})
    median = {p: float(np.median([easy[(p, t)]["target_distance_cm"] for t in targets])) for p in (2, 20)}
    closer = median[2] < median[20]
    shares = {
        "the easy targets": {p: float(np.mean([body_share(easy[(p, t)]) for t in targets])) for p in (2, 20)},
        **{
            f"figure 4's target, {reading}": {p: body_share(r["fig4"][reading][(p, 1.0)]) for p in (2, 20)}
            for reading in r["fig4"]
            if (2, 1.0) in r["fig4"][reading] and (20, 1.0) in r["fig4"][reading]
        },
    }
    focused = all(s[20] < s[2] for s in shares.values())
    out.append(
        (
            "6",
            "For targets that can easily be reached, png 2 brings the joint closer than png 20; png 20 focuses the deviation on the limb.",
            verdict(closer and focused, closer or focused),
            f"{len(targets)} targets 10–20 cm from the nearest recorded position of the right hand (sca 1): median hand to "
            f"target {median[2]:.1f} cm at png 2, {median[20]:.1f} cm at png 20 (without control "
            f"{np.median([easy[(2, t)]['baseline_distance_cm'] for t in targets]):.1f}). The body's share of the deviation, "
            "body / (body + arm), png 2 / png 20: "
            + ", ".join(f"{label} {s[2]:.0%} / {s[20]:.0%}" for label, s in shares.items())
            + ". Rule: closer if png 2's median is the smaller; focused if png 20's share is the smaller in every setting.",
        )
    )

    cells5 = r["fig5"]["x forward"]
    order = sorted(cells5, key=lambda k: cells5[k]["recorded_cm"])
    near, far = order[: len(order) // 2], order[len(order) - len(order) // 2 :]
    share_near = float(np.mean([body_share(cells5[k]) for k in near]))
    share_far = float(np.mean([body_share(cells5[k]) for k in far]))
    whole_body_far = share_far > 1.1 * share_near
    starts = r["initial"]
    by_target = {}
    for (name, _), m in starts.items():
        by_target.setdefault(name, []).append((m["initial_cm"], m["target_distance_cm"]))
    spread = {t: max(f for _, f in v) / max(min(f for _, f in v), 1e-9) for t, v in by_target.items()}
    correlation = {t: float(np.corrcoef(np.array(v).T)[0, 1]) if len(v) > 2 else float("nan") for t, v in by_target.items()}
    depends = sum(v > 1.25 for v in spread.values()) > len(spread) / 2
    out.append(
        (
            "7",
            "Near targets are reached by moving the limb, far ones by moving the whole body; whether a target can be reached "
            "depends on the initial pose sequence.",
            verdict(whole_body_far and depends, whole_body_far or depends),
            f"the body's share of the deviation, x forward grid: the half of the targets nearest the recorded hand positions "
            f"{share_near:.0%}, the farther half {share_far:.0%}. From {len(starts) // max(len(by_target), 1)} initial sequences "
            "of dance_b each, hand to target with control (cm), from the sequence where the recorded hand is nearest the target "
            "to the farthest, the farthest over the nearest, and the correlation of the recorded hand's distance there with "
            "the distance reached: "
            + "; ".join(
                f"{t}: " + ", ".join(f"{f:.1f}" for _, f in sorted(v)) + f" ({spread[t]:.2f}×, r = {correlation[t]:.2f})"
                for t, v in by_target.items()
            )
            + ". Rule: the whole body if the far half's share is over 1.1× the near half's; depends if for most targets the "
            "farthest distance reached is over 1.25× the nearest.",
        )
    )
    return out


def study_findings(study: dict) -> list[tuple[str, str, str, str]]:
    """The instrument study's two sentences, with the counts beside their verdicts."""
    short, long_, plain = study["short"], study["long"], study["no control"]
    periodic = short["periodicity"] > long_["periodicity"]
    melodic = short["recurring_trigrams"] > long_["recurring_trigrams"]
    often = short["hand_at_target"] >= 1.5 * plain["hand_at_target"]
    occasionally = 0 < short["distant_by_others"] <= 1 / 3
    return [
        (
            "i",
            "A short excerpt gives partly periodic motion and recurring melodic patterns.",
            verdict(periodic and melodic, periodic or melodic),
            f"periodicity {short['periodicity']:.2f} from the short excerpt against {long_['periodicity']:.2f} from the long one "
            f"with the same control (without control the long excerpt repeats at its own loop, {plain['periodicity']:.2f} at "
            f"{plain['period_s']:.2f} s); recurring three-note patterns (the share of the struck filters' three-filter sequences "
            f"that recur): {short['recurring_trigrams']:.0%} from the short excerpt, {long_['recurring_trigrams']:.0%} from the long "
            f"one, {plain['recurring_trigrams']:.0%} without control. Rule: each side holds if the short excerpt's figure is the larger.",
        ),
        (
            "ii",
            "The controlled joint often strikes the filter at its target; other joints occasionally strike distant filters.",
            verdict(often and occasionally, often or occasionally),
            f"the right hand struck at or next to the target filter {short['hand_at_target_count']} times in "
            f"{short['hand_strikes']} ({short['hand_at_target']:.0%}), without control {plain['hand_at_target_count']} in "
            f"{plain['hand_strikes']} ({plain['hand_at_target']:.0%}); other joints struck three or more filters from the "
            f"target {short['distant_by_others_count']} times in all {short['strikes']} strikes ({short['distant_by_others']:.0%}). "
            "Rule: often if at least 1.5× the rate without control; occasionally if at most a third of all strikes.",
        ),
    ]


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


def run_mode(model, motions, grid: Grid, additions: dict) -> dict:
    """Every experiment in one mode (the engine's ``additions``)."""
    runs = Runs(model, motions, grid.seconds, additions)
    easy = easy_targets(runs, grid.easy_targets)
    (a, b), motion = runs.ranges[1], runs.motions[1]
    hand = motion.positions()[a:b, motion.skeleton.index(HAND)]
    targets = {
        "figure 4's": READINGS["x forward"](-60.0, 0.0, 0.0),
        "a recorded one": tuple(np.round(hand[int(np.argmax(np.linalg.norm(hand - hand.mean(0), axis=-1)))], 1)),
        "an easy one": easy[0],
    }
    return {
        "fig2": fig2(runs, grid),
        "fig3": fig3(runs, grid),
        "fig4": {reading: fig4(runs, grid, reading) for reading in READINGS},
        "fig5": {reading: fig5(runs, grid, reading) for reading in READINGS},
        "easy": easy_reaches(runs, easy),
        "initial": initial_sequences(runs, targets, grid.initial_ranges),
        "future": future_work(runs),
        "study": instrument_study(model, motions[1], grid.study_seconds, grid.short_excerpt_s, additions),
        "runs": runs,
    }


def run_all(model, motions, grid: Grid) -> dict:
    return {mode: run_mode(model, motions, grid, additions) for mode, additions in MODES.items()}


def draw_figures(r: dict, figures: Path, frame: int = 40) -> dict[str, list[str]]:
    """The paper's figures 2-5 from one mode's runs, panel for panel as `CAPTIONS` lists them: frame 40 of
    dance_a, the original mocap first. Returns each figure's panel titles as drawn."""
    runs: Runs = r["runs"]
    skel = runs.motions[0].skeleton
    original = runs.motions[0].positions()[frame % runs.ranges[0][1]]
    pose = lambda **kw: runs.motion(**kw).positions()[frame]  # noqa: E731
    drawn = {}

    def panels(name, settings, titles, **look):
        drawn[name] = ["original mocap", *titles]
        stick_panel(figures / name, [original] + [pose(**kw) for kw in settings], drawn[name], skel, **look)

    enc_int = [(int(e), int(k)) for e, k in caption_panels("enc_int.png")]
    panels(
        "enc_int.png",
        [{"orient": Orient(SHOULDER, PAPER_EULER, e, k)} for e, k in enc_int],
        [f"enc {e} int {k}" for e, k in enc_int],
        box=SHOULDER,
    )
    angles = [a for (a,) in caption_panels("euler_sweep.png")]
    panels(
        "euler_sweep.png",
        [{"orient": Orient(SHOULDER, (0.0, 0.0, a), 5, 5)} for a in angles],
        [f"{a:.1f}°" for a in angles],
        box=SHOULDER,
    )
    target = READINGS["x forward"](-60.0, 0.0, 0.0)
    settings = [(int(p), s) for p, s in caption_panels("png_sca.png")]
    panels(
        "png_sca.png",
        [{"reach": ReachTarget(HAND, target, p, s, "paper")} for p, s in settings],
        [f"png {p} sca {s:.1f}" for p, s in settings],
        box="right_elbow",
        balls=[None] + [target] * len(settings),
        view="side",
    )
    grid = caption_panels("targets")
    for reading, view in (("x forward", "side"), ("x sideways", "front")):
        targets = [READINGS[reading](x, y, 0.0) for x, y in grid]
        panels(
            f"targets_{reading.split()[1]}.png",
            [{"reach": ReachTarget(HAND, t, 20, 1.0, "paper")} for t in targets],
            [f"x{x:.1f} y{y:.1f}" for x, y in grid],
            box="right_elbow",
            balls=[None] + targets,
            view=view,
        )
    return drawn


def pair(paper, defaults, show) -> str:
    """One cell: the paper's method's figure, then the defaults' in brackets."""
    return f"{show(paper)} ({show(defaults)})"


def paired(paper: dict, defaults: dict, show) -> dict:
    """Each cell of a table `pair`ed."""
    return {k: pair(v, defaults[k], show) for k, v in paper.items()}


def verdict_lines(paper: list, defaults: list) -> list[str]:
    """Findings in both modes as the page lists them: the sentence, both verdicts, then both sets of numbers."""
    return [
        f"- **{n}.** *{sentence}* The paper's method alone: **{v}**; the workbench's defaults: **{dv}**.\n"
        f"  - The paper's method alone: {numbers}\n  - The workbench's defaults: {dnumbers}"
        for (n, sentence, v, numbers), (_, _, dv, dnumbers) in zip(paper, defaults)
    ]


def verdicts(results: dict) -> dict:
    """Both modes' findings and the instrument study's, as results.json holds them."""
    return {
        mode: [
            {"finding": n, "sentence": sentence, "verdict": v, "numbers": numbers}
            for n, sentence, v, numbers in findings(r) + study_findings(r["study"])
        ]
        for mode, r in results.items()
    }


def markdown(results: dict, grid: Grid, model_name: str) -> str:
    p, d = results["paper"], results["defaults"]
    runs: Runs = p["runs"]
    md = [
        f"# The paper's experiments, measured\n\nModel `{model_name}`; clips {', '.join(CLIPS)}, each played from its start "
        f"for {grid.seconds:g} s over its trained part only (frames {', '.join(f'[{a}, {b})' for a, b in runs.ranges)}: the held-out "
        "ends, the material the model seldom saw, are left out, as the paper leaves out what seldom appears), figures the mean "
        "over both clips. Generated by `python benchmarks/paper_experiments.py`, which also writes the verdicts to "
        "`docs/results.json`. Distances in cm relative to the root; angles in degrees.\n",
        "**Two modes.** Every experiment runs twice. **The paper's method alone** is what the paper describes: the "
        "autoencoder's passes with the joint overwritten, the latent difference of the nearest recorded windows, the blended "
        "stream. **The workbench's defaults** add three things of its own (docs/design.md): a notch at the hop frequency after "
        "the blender, a glide on what the controls add, and the model's alignment of the controlled windows (none for "
        f"this model: its card has {'no share' if runs.model.align is None else f'share {runs.model.align}'}). "
        "**In every table the first figure is the paper's method alone and the one in brackets the workbench's defaults**; "
        "each finding has both verdicts; the figures' panels show the paper's method alone.\n",
        "Each run is measured against the **original mocap** at the frames the playhead read and against the stream "
        "**without control** at the same number of passes, in the same mode (`workbench/core/performance/perform.py`); the "
        "controlled joint's **limb** (its arm) is measured apart from the rest of the **body**. Realism: the distance of each "
        "generated pose to its nearest recorded pose (root mean square over the points), and the share of joint orientations "
        "beyond the range the recording shows (bone lengths cannot break: forward kinematics keeps them).\n",
    ]

    cells, alone = p["fig2"]["cells"], p["fig2"]["alone"]
    dcells, dalone = d["fig2"]["cells"], d["fig2"]["alone"]
    encs, ints = list(grid.enc), list(range(max(grid.enc) + 1))
    md.append("## Figure 2 · Orientation control: enc / int (right shoulder at Euler (0, 0, −120))\n")
    md.append(
        "*int* is the number of passes in which the joint is overwritten (docs/design.md §4): int = 0 is iterative "
        "autoencoding alone, so its column equals the stream without control.\n"
    )
    for title, key in (
        ("Orientation error of the right shoulder (degrees, output against the set orientation)", "orientation_error_deg"),
        ("The body without the right arm, moved from the stream without control at the same enc (cm)", "body_deviation_cm"),
        ("The right arm, moved from the same (cm)", "limb_deviation_cm"),
    ):
        md.append(f"\n{title}:\n")
        md.append(grid_table(paired(cells, dcells, lambda v: f"{v[key]:.1f}"), "enc", encs, "int", ints, fmt="{}"))
    md.append("\nAgainst the original mocap instead, the right arm / the rest of the body (cm; iteration drift included):\n")
    md.append(
        grid_table(
            paired(cells, dcells, lambda v: f"{v['mocap_limb_deviation_cm']:.1f} / {v['mocap_body_deviation_cm']:.1f}"),
            "enc",
            encs,
            "int",
            ints,
            fmt="{}",
        )
    )
    md.append("\nNo joint held (iterative autoencoding alone), against the original mocap (cm):\n")
    plain_cm = paired(alone, dalone, lambda v: f"{v['plain_mocap_deviation_cm']:.1f}")
    plain_pose = paired(alone, dalone, lambda v: f"{v['plain_nearest_pose_cm']:.1f}")
    md.append(
        table(
            ["enc"] + [str(e) for e in encs],
            [["all points"] + [plain_cm[e] for e in encs], ["nearest recorded pose"] + [plain_pose[e] for e in encs]],
        )
        + "\n"
    )
    md.append(
        "The panels as the paper's caption lists them: the original mocap, then enc 1 int 1, enc 5 int 0, enc 5 int 3, "
        "enc 5 int 5, enc 10 int 6, enc 10 int 10; frame 40 of dance_a, the red box along the held upper arm.\n"
    )
    md.append(
        "![Figure 2: the original mocap, then the caption's enc/int panels; the red box is the controlled upper arm](figures/enc_int.png)\n"
    )

    sweep, dsweep, pull, dpull = p["fig3"]["sweep"], d["fig3"]["sweep"], p["fig3"]["pull"], d["fig3"]["pull"]
    md.append("## Figure 3 · Orientation control: the third Euler angle from 180° to −120° (enc = int = 5)\n")
    md.append(
        "The paper gives (0°, 0°, −120°) and names no convention. The workbench reads Euler angles as **intrinsic XYZ in the "
        'joint\'s parent frame** (`quat_from_euler(angles, "XYZ")`; docs/design.md, *Units, axes, conventions*). With one '
        "angle set, intrinsic and extrinsic rotations are the same rotation, and the clips' rest pose holds no rotation, so "
        "the parent's frame at rest is the parent's own frame: the readings that remain differ in the axis the third angle "
        "turns about. The sweep is run in the workbench's reading, and the figure's six angles in two others: "
        + "; ".join(f"**{o}**, {text}" for o, text in EULER_READINGS.items())
        + ".\n"
    )
    xyz, dxyz = sweep["XYZ"], dsweep["XYZ"]
    md.append(
        table(
            [
                "angle (XYZ)",
                "error (deg)",
                "without control (deg)",
                "arm moved (cm)",
                "body moved (cm)",
                "nearest recorded pose (cm)",
                "beyond recorded range",
            ],
            [
                [a]
                + [
                    pair(xyz[a], dxyz[a], show)
                    for show in (
                        lambda m: f"{m['orientation_error_deg']:.1f}",
                        lambda m: f"{m['baseline_orientation_error_deg']:.1f}",
                        lambda m: f"{m['limb_deviation_cm']:.1f}",
                        lambda m: f"{m['body_deviation_cm']:.1f}",
                        lambda m: f"{m['nearest_pose_cm']:.1f}",
                        lambda m: f"{m['range_violations']:.1%}",
                    )
                ]
                for a in xyz
            ],
        )
    )
    shown = [int(a) for (a,) in caption_panels("euler_sweep.png")]
    md.append(
        "\nThe figure's angles in each reading: the arm moved / the rest of the body moved (cm), and the nearest recorded pose (cm):\n"
    )
    md.append(
        table(
            ["reading"] + [f"{a}°" for a in shown],
            [
                [f"{o}: {text}"]
                + [
                    pair(
                        sweep[o][a],
                        dsweep[o][a],
                        lambda m: f"{m['limb_deviation_cm']:.1f} / {m['body_deviation_cm']:.1f}, {m['nearest_pose_cm']:.1f}",
                    )
                    for a in shown
                ]
                for o, text in EULER_READINGS.items()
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
                [lab, f"{pull[lab]['nearest_recorded_deg']:.0f}"]
                + [f"{pull[lab][k]['kept']:.0%} ({dpull[lab][k]['kept']:.0%})" for k in ks]
                for lab in pull
            ],
        )
        + "\n"
    )
    md.append("![Figure 3: the original mocap, then the caption's angles](figures/euler_sweep.png)\n")

    md.append("## Figures 4 and 5 · Position control, and which axes the paper's targets use\n")
    md.append(
        "The paper gives its targets relative to the hip — (−60, 0, 0) for figure 4, x ±60 and y ±120 for figure 5 — without "
        "naming its axes, and its figures were not available to this project to read them from. y spans twice x, which fits a "
        "vertical axis (the hand ranges from about −90 cm to +110 cm around the pelvis) and the +Y-up convention every mocap "
        "exporter here uses, so y is read as up. x is either the dancer's **forward** (our +X, the DeepMimic clips' own axis: "
        "(−60, 0, 0) lies behind the pelvis) or its **side** (the horizontal of a frontal view, our +Z, the dancer's right: "
        "(−60, 0, 0) lies to its left): both readings are run.\n"
    )
    for reading, cells4 in p["fig4"].items():
        d4 = d["fig4"][reading]
        pngs, scas = sorted({q for q, _ in cells4}), sorted({s for _, s in cells4})
        md.append(f"### Figure 4, {reading}: right hand toward (−60, 0, 0), png × sca\n")
        md.append(
            f"Distance of the right hand to the target (cm; without control {cells4[(pngs[0], 0.0)]['baseline_distance_cm']:.1f} "
            f"({d4[(pngs[0], 0.0)]['baseline_distance_cm']:.1f})):\n"
        )
        md.append(grid_table(paired(cells4, d4, lambda v: f"{v['target_distance_cm']:.1f}"), "png", pngs, "sca", scas, fmt="{}"))
        md.append("\nThe right arm / the rest of the body moved from the stream without control (cm):\n")
        md.append(
            grid_table(
                paired(cells4, d4, lambda v: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f}"),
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
                paired(cells4, d4, lambda v: f"{v['nearest_pose_cm']:.1f} / {v['range_violations']:.0%}"),
                "png",
                pngs,
                "sca",
                scas,
                fmt="{}",
            )
        )
        md.append("")
    md.append(
        "![Figure 4, x forward, seen from the side: the caption's png/sca panels; the red ball is the target, the red box the "
        "reaching forearm](figures/png_sca.png)\n"
    )

    for reading, cells5 in p["fig5"].items():
        d5 = d["fig5"][reading]
        xs, ys = sorted({x for _, x in cells5}), sorted({y for y, _ in cells5})
        md.append(f"### Figure 5, {reading}: target grid (png 20, sca 1, z = 0)\n")
        md.append("Distance of the right hand to the target with control / without (cm):\n")
        md.append(
            grid_table(
                paired(cells5, d5, lambda v: f"{v['target_distance_cm']:.1f} / {v['baseline_distance_cm']:.1f}"),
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
                    k: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f} "
                    f"({d5[k]['limb_deviation_cm']:.1f} / {d5[k]['body_deviation_cm']:.1f}); {v['recorded_cm']:.0f}"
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
    for reading, view in (("x forward", "side"), ("x sideways", "front")):
        md.append(
            f"![Figure 5, {reading}, seen from the {view}: the caption's six targets](figures/targets_{reading.split()[1]}.png)\n"
        )

    easy, deasy = p["easy"], d["easy"]
    targets = sorted({t for _, t in easy})
    recorded = cKDTree(runs.hands())
    md.append("### Targets that can easily be reached\n")
    md.append(
        f"{len(targets)} targets drawn at random 10–20 cm from a recorded position of the right hand (`easy_targets`), "
        "png 2 and png 20 at sca 1: hand to target (cm) and the body's share of the deviation, body / (body + arm):\n"
    )
    md.append(
        table(
            ["target (cm)", "from any recorded (cm)", "without control", "png 2", "png 20", "body's share, png 2", "png 20"],
            [
                [
                    str(t),
                    f"{recorded.query(t)[0]:.1f}",
                    pair(easy[(2, t)], deasy[(2, t)], lambda m: f"{m['baseline_distance_cm']:.1f}"),
                    *(pair(easy[(q, t)], deasy[(q, t)], lambda m: f"{m['target_distance_cm']:.1f}") for q in (2, 20)),
                    *(pair(easy[(q, t)], deasy[(q, t)], lambda m: f"{body_share(m):.0%}") for q in (2, 20)),
                ]
                for t in targets
            ],
        )
        + "\n"
    )

    starts, dstarts = p["initial"], d["initial"]
    md.append("### The initial pose sequence\n")
    md.append(
        f"Three targets (x forward, png 20, sca 1), each from {grid.initial_ranges} initial pose sequences of "
        f"{runs.model.config.seq_len * 2} frames of dance_b, where the playhead then loops: spread from where the recorded "
        "hand is nearest the target to where it is farthest.\n"
    )
    md.append(
        table(
            [
                "target",
                "initial sequence (frames)",
                "recorded hand to target there (cm)",
                "with control (cm)",
                "without (cm)",
                "arm / body moved (cm)",
                "nearest recorded pose (cm)",
            ],
            [
                [
                    f"{name} {m['target']}",
                    f"{m['range'][0]}–{m['range'][1]}",
                    f"{m['initial_cm']:.1f}",
                    *(
                        pair(m, dstarts[key], show)
                        for show in (
                            lambda v: f"{v['target_distance_cm']:.1f}",
                            lambda v: f"{v['baseline_distance_cm']:.1f}",
                            lambda v: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f}",
                            lambda v: f"{v['nearest_pose_cm']:.1f}",
                        )
                    ),
                ]
                for key, m in starts.items()
                for name in [key[0]]
            ],
        )
    )

    md.append("\n## The paper's findings\n")
    md.append(
        "The paper's statements are paraphrased; each verdict follows the rule stated beside its numbers, first for the "
        "paper's method alone, then for the workbench's defaults.\n"
    )
    md.extend(verdict_lines(findings(p), findings(d)))

    study, dstudy = p["study"], d["study"]
    md.append("\n## The instrument study\n")
    md.append(
        f"The paper's set-up: the wearable sensor's orientation, in cylindrical coordinates, is discretised onto the 10 × 10 "
        f"filters and gives the right hand's target (png 20, sca 1); the hands and feet strike the filters they come within "
        f"25 cm of. The sensor is simulated (`sensor_path`: turning through the front half of the cylinder and back in 8 s, "
        f"tilting ±35° every 4 s); dance_b plays for {grid.study_seconds:g} s from a short excerpt (frames "
        f"{study['short']['range'][0]}–{study['short']['range'][1]}) and from its whole trained part, and without control for "
        "reference. *Periodicity* is the largest autocorrelation of the strike pattern (frames × filters) at a lag of 0.2–3 s; "
        "*recurring patterns* the share of the struck filters' three-filter sequences that occur more than once; "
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
                "recurring patterns",
                "right hand at the target",
                "other joints' share",
                "other joints far from the target",
                "of all strikes",
            ],
            [
                [lab]
                + [
                    pair(s, dstudy[lab], show)
                    for show in (
                        lambda v: f"{v['strikes']}",
                        lambda v: f"{v['distinct']}",
                        lambda v: f"{v['periodicity']:.2f} at {v['period_s']:.2f} s",
                        lambda v: f"{v['recurring_trigrams']:.0%}",
                        lambda v: f"{v['hand_at_target_count']} of {v['hand_strikes']}",
                        lambda v: f"{v['others_share']:.0%}",
                        lambda v: f"{v['others_far']:.0%}",
                        lambda v: f"{v['distant_by_others_count']}, {v['distant_by_others']:.0%}",
                    )
                ]
                for lab, s in study.items()
            ],
        )
        + "\n"
    )
    md.extend(verdict_lines(study_findings(study), study_findings(dstudy)))
    md.append(
        "\n![Strikes over time (the paper's method alone): the filter struck, by joint, with the sensor's target filter in grey](figures/instrument_study.png)\n"
    )
    md.append(
        "Listen: [instrument_study.wav](figures/instrument_study.wav) (the first 6 s from the short excerpt, the paper's method "
        "alone; notebook 07 plays it). Figure 6, the dancer among the filters in successive stills of the view: "
        "![Figure 6: six stills of the view half a second apart, the struck filters lit](figures/instrument_stills.png)\n"
    )

    fw, dfw = p["future"], d["future"]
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
                [lab]
                + [
                    pair(m, dfw[lab], show) if key is None or key in m else ""
                    for key, show in (
                        ("orientation_error_deg", lambda v: f"{v['orientation_error_deg']:.1f}"),
                        ("target_distance_cm", lambda v: f"{v['target_distance_cm']:.1f}"),
                        ("baseline_distance_cm", lambda v: f"{v['baseline_distance_cm']:.1f}"),
                        (None, lambda v: f"{v['limb_deviation_cm']:.1f} / {v['body_deviation_cm']:.1f}"),
                        (None, lambda v: f"{v['nearest_pose_cm']:.1f}"),
                        (None, lambda v: f"{v['range_violations']:.1%}"),
                    )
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
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    results = run_all(model, motions, grid)
    results["paper"]["panels"] = draw_figures(results["paper"], figures)
    bank = BankConfig()
    strikes_figure(figures / "instrument_study.png", results["paper"]["study"], bank)
    audio = results["paper"]["study"]["short"]["audio"][: 6 * bank.sample_rate]
    save_wav(resample_poly(audio, 1, 2, axis=0), figures / "instrument_study.wav", bank.sample_rate // 2)
    name = "models/" + model.path.name if model.path.parent.name == "models" else str(model.path)
    text = markdown(results, grid, name)
    previous = (out / "results.md").read_text() if (out / "results.md").is_file() else ""
    kept = previous[previous.index(STAGE_HEADING) :] if STAGE_HEADING in previous else ""
    (out / "results.md").write_text(text + ("\n" + kept if kept else ""))
    (out / "results.json").write_text(
        json.dumps({"model": name, "modes": MODE_NAMES, "findings": verdicts(results)}, indent=1, ensure_ascii=False) + "\n"
    )
    print(text)
    return results


if __name__ == "__main__":
    main()
