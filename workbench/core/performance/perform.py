"""Offline performances: run the engine with fixed controls as fast as possible, and measure them.

Each measure compares the controlled stream with two references over the same frames: the *plain*
stream (the same model, recording, playhead and number of passes, no joint held: what the controls are
responsible for) and the *recording* itself at the frames the playhead read (the original mocap). The
controlled joints' limbs are measured apart from the rest of the body, and realism is measured as the
distance of each generated pose to its nearest recorded pose and as the share of joint orientations
beyond the range the recording shows (docs/design.md §4–5; the paper's experiments in docs/results.md).
`alignment_for` measures whether a trained body trembles under its controls, for its card.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..engine.engine import Engine, Frames
from ..errors import ControlError
from ..model.trained import Model
from ..motion.motion import FPS, Motion
from ..quat import quat_angle

__all__ = [
    "PAPER_ALONE",
    "Orient",
    "ReachTarget",
    "perform",
    "stream_motion",
    "nearest_pose_cm",
    "range_violations",
    "controlled_stream",
    "alignment_for",
]

#: the held poses (a joint's common name, Euler degrees at enc = int = 10) and reaches (a hand's, and its
#: target's offset from the hand's mean position in cm, at png 20, sca 1) by which a model's controls are
#: judged (#16): one pose does not rank models (a model's figure for the paper's pose moved 0.75x .. 6.7x
#: from seed to seed), so each control takes several, the paper's first (docs/results.md, Figure 2; the
#: right hand 30 cm up and 20 cm out), then their mirrors and two more
HELD_POSES = (
    ("right_shoulder", (0, 0, -120)),
    ("left_shoulder", (0, 0, -120)),
    ("right_shoulder", (0, 0, -60)),
    ("right_shoulder", (60, 0, -90)),
)
REACHES = (("right_hand", (0, 30, 20)), ("left_hand", (0, 30, -20)), ("right_hand", (30, 0, 0)), ("left_hand", (30, -20, 0)))
#: the acceleration under a control, against the recording's, beyond which a model trembles (#16's goal)
TREMBLES = 1.5
#: the alignment's shares for a model that trembles under its controls, the least first: the first that brings its
#: body within `TREMBLES`, or the last (docs/results.md, *The alignment, by the model*: a larger share steadies
#: more and damps the dance under a control more, and lets a reach take the body further from the recording)
ALIGN_SHARES = (0.5, 0.8)
#: the fewest and the most frames of each stream that `alignment_for` measures: the clip's own length between them,
#: so that a long clip is measured over the poses it comes to later too (a CMU model steady over its first 400
#: frames, 0.97x, trembled at 3.50x over 1000), and a short one over several loops
ALIGNMENT_FRAMES = (400, 1000)


@dataclass(frozen=True)
class Orient:
    """Joint orientation control for a performance (see `Engine.set_orientation`)."""

    joint: str
    euler: tuple[float, float, float]
    enc: int = 5
    int: int = 5
    order: str = "XYZ"


@dataclass(frozen=True)
class ReachTarget:
    """Joint position control for a performance (see `Engine.set_reach`); png None: the method's default."""

    joint: str
    target: tuple[float, float, float]
    png: int | None = None
    sca: float = 1.0
    method: str = "grip"


#: the engine with none of what the workbench adds to the paper's method: no notch at the hop frequency, no glide
#: on what the controls add, no alignment of the controlled windows (docs/design.md)
PAPER_ALONE = {"notch": None, "glide": None, "align": None}


def _render(
    model, motion, n_frames, frames_range, hop, orient=None, reaches=(), enc=1, additions=None
) -> tuple[Frames, np.ndarray, Engine]:
    """The stream with these controls, and the recording frame each of its frames was decoded from."""
    engine = Engine(model, motion, hop=hop, **(additions or {}))
    engine.set_playhead(start=frames_range[0], stop=frames_range[1], increment=hop)
    engine.set_iterations(enc=enc)
    if orient is not None:
        engine.set_orientation(orient.joint, euler=orient.euler, order=orient.order, enc=orient.enc, int=orient.int)
    for r in reaches:
        engine.set_reach(r.joint, r.target, png=r.png, sca=r.sca, method=r.method)
    steps = [engine.step() for _ in range(-(-n_frames // hop))]
    heads = np.concatenate([s.playhead + np.arange(len(s)) for s in steps])[:n_frames]
    return Frames.join(steps, n_frames), heads, engine


def stream_motion(frames: Frames, recording: Motion, hop: int, heads: np.ndarray | None = None) -> Motion:
    """The generated frames as a `Motion`, the root kept on the vertical axis at the recording's height
    at ``heads`` (the recording frame of each generated frame; None: read on from ``frames.playhead``)."""
    if heads is None:
        steps = np.arange(len(frames)) // hop
        heads = frames.playhead + steps * hop + np.arange(len(frames)) % hop
    root = np.zeros((len(frames), 3))
    root[:, 1] = recording.root_positions[np.clip(heads, 0, recording.n_frames - 1), 1]
    return Motion(recording.skeleton, frames.rotations, root, FPS, f"performance on {recording.source}", "cm")


def nearest_pose_cm(positions: np.ndarray, recording: Motion) -> float:
    """Mean distance of each pose ``(T, P, 3)`` to the recording's nearest pose, as the root mean square
    over the points (cm): how far the stream strays from every pose the dancer was recorded in."""
    recorded = recording.positions()
    tree = cKDTree(recorded.reshape(len(recorded), -1))
    distance, _ = tree.query(np.asarray(positions).reshape(len(positions), -1))
    return float(distance.mean() / np.sqrt(recorded.shape[1]))


def range_violations(rotations: np.ndarray, recording: Motion) -> float:
    """The share of (frame, joint) orientations farther from the joint's mean orientation in the
    recording than any recorded one: a joint bent beyond the range the dancer showed."""
    recorded = recording.rotations
    signs = np.where((recorded * recorded[:1]).sum(-1, keepdims=True) < 0, -1.0, 1.0)
    mean = (recorded * signs).mean(0)
    mean /= np.linalg.norm(mean, axis=-1, keepdims=True)
    reach = quat_angle(recorded, mean[None]).max(0)
    return float((quat_angle(np.asarray(rotations), mean[None]) > reach[None] + 1e-6).mean())


def acceleration(positions: np.ndarray) -> float:
    """Mean |second difference| of ``positions (T, P, 3)`` in cm/s² at 50 fps: how much the body jerks."""
    return float(np.linalg.norm(np.diff(positions, 2, axis=0), axis=-1).mean() * FPS**2)


def hop_band_share(positions: np.ndarray, hop: int = 4, half_width: float = 1.0) -> float:
    """The share of the velocity's energy within ``half_width`` Hz of the hop frequency (12.5 Hz at hop 4),
    where the blender's overlapping windows wobble when they disagree (docs/design.md §2)."""
    velocity = np.diff(positions, axis=0).reshape(len(positions) - 1, -1)
    velocity = velocity - velocity.mean(0)
    power = np.abs(np.fft.rfft(velocity * np.hanning(len(velocity))[:, None], axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(velocity), 1 / FPS)
    band = np.abs(freqs - FPS / hop) <= half_width
    return float(power[band].sum() / power[1:].sum())


def smoothness(positions: np.ndarray, recording: Motion, hop: int = 4) -> dict:
    """A stream's `acceleration` and `hop_band_share` as ratios to the recording's, the recording looped to
    the stream's length as the playhead loops it (each loop's jump counts on both sides)."""
    recorded = recording.positions()
    looped = np.resize(recorded, (len(positions),) + recorded.shape[1:])
    return {
        "acceleration_ratio": acceleration(positions) / acceleration(looped),
        "hop_band_ratio": hop_band_share(positions, hop) / hop_band_share(looped, hop),
    }


def perform(
    model: Model,
    motion: Motion,
    seconds: float | None = None,
    frames_range=None,
    orient: Orient | None = None,
    reach: ReachTarget | tuple[ReachTarget, ...] | None = None,
    hop: int = 4,
    enc: int = 1,
    additions: dict | None = None,
):
    """Render a performance; return ``(Motion, metrics)``.

    ``orient`` holds one joint's orientation; ``reach`` is one joint's target or several (both methods
    at once on different joints, or several joints reaching, as the paper's future work proposes);
    ``enc`` the passes per step when no joint's orientation is held (iterative autoencoding alone);
    ``additions`` the `Engine`'s ``notch``, ``glide`` and ``align`` (None: its defaults; `PAPER_ALONE`: the
    paper's method alone), for the controlled stream and the plain one alike.
    ``metrics`` holds ``frames``, ``seconds``, ``step_ms_p50``, ``step_ms_p99``, and, each against the
    plain stream (``…_cm``) and against the recording (``mocap_…``, ``plain_mocap_…``: the original
    mocap at the frames the playhead read), the mean per-point distance of all points
    (``deviation_cm``), of the controlled joints' limbs (``limb_…``) and of the rest of the body
    (``body_…``); realism: ``nearest_pose_cm`` and ``range_violations`` (and ``plain_…`` of both); when
    orienting ``orientation_error_deg`` (controlled joint vs the set orientation) and
    ``baseline_orientation_error_deg`` (the plain stream's); when reaching ``target_distance_cm`` and
    ``baseline_distance_cm`` (the joint's mean distance to its target with the control and in the plain
    stream; with several joints, their mean, and per joint in ``…_by_joint``).
    """
    reaches = () if reach is None else (reach,) if isinstance(reach, ReachTarget) else tuple(reach)
    a, b = frames_range or (0, motion.n_frames)
    n_frames = int(round((seconds if seconds is not None else (b - a) / FPS) * FPS))
    if n_frames < 1:
        raise ControlError(f"a performance needs at least one frame, got {seconds} s")

    out, heads, engine = _render(model, motion, n_frames, (a, b), hop, orient, reaches, enc, additions)
    plain, _, _ = _render(model, motion, n_frames, (a, b), hop, enc=engine.controls.enc, additions=additions)
    skeleton = motion.skeleton
    mocap = motion.positions()[heads]
    limb = np.zeros(len(skeleton.names), dtype=bool)
    for name in [o.joint for o in (orient,) if o is not None] + [r.joint for r in reaches]:
        limb[list(skeleton.limb(skeleton.index(name)))] = True

    def apart(positions, reference):
        d = np.linalg.norm(positions - reference, axis=-1)
        return float(d.mean()), float(d[:, limb].mean()) if limb.any() else 0.0, float(d[:, ~limb].mean())

    times = np.array(engine.step_times_ms)
    metrics = {
        "frames": int(len(out)),
        "seconds": len(out) / FPS,
        "step_ms_p50": float(np.percentile(times, 50)),
        "step_ms_p99": float(np.percentile(times, 99)),
    }
    for prefix, (positions, reference) in {
        "": (out.positions, plain.positions),
        "mocap_": (out.positions, mocap),
        "plain_mocap_": (plain.positions, mocap),
    }.items():
        whole, limb_cm, body_cm = apart(positions, reference)
        metrics.update(
            {f"{prefix}deviation_cm": whole, f"{prefix}limb_deviation_cm": limb_cm, f"{prefix}body_deviation_cm": body_cm}
        )
    metrics.update(
        nearest_pose_cm=nearest_pose_cm(out.positions, motion),
        plain_nearest_pose_cm=nearest_pose_cm(plain.positions, motion),
        range_violations=range_violations(out.rotations, motion),
        plain_range_violations=range_violations(plain.rotations, motion),
    )
    metrics.update(_control_errors(engine, out, plain, skeleton, orient, reaches))
    return stream_motion(out, motion, hop, heads), metrics


def _control_errors(engine, out, plain, skeleton, orient, reaches) -> dict:
    """How near the controlled joints came to what was set, with the control and in the plain stream."""
    found = {}
    if orient is not None:
        joint, q = engine.controls.orientation.joint, engine.controls.orientation.quat
        found["orientation_error_deg"] = float(np.degrees(quat_angle(out.rotations[:, joint], q)).mean())
        found["baseline_orientation_error_deg"] = float(np.degrees(quat_angle(plain.rotations[:, joint], q)).mean())
    if reaches:
        distance, baseline = {}, {}
        for r in reaches:
            point, target = skeleton.index(r.joint), np.asarray(r.target, dtype=np.float64)
            distance[r.joint] = float(np.linalg.norm(out.positions[:, point] - target, axis=-1).mean())
            baseline[r.joint] = float(np.linalg.norm(plain.positions[:, point] - target, axis=-1).mean())
        found.update(
            target_distance_cm=float(np.mean(list(distance.values()))),
            baseline_distance_cm=float(np.mean(list(baseline.values()))),
        )
        if len(reaches) > 1:
            found.update(target_distance_cm_by_joint=distance, baseline_distance_cm_by_joint=baseline)
    return found


def controlled_stream(
    model: Model,
    motion: Motion,
    frames: int,
    control: str,
    pose=None,
    hop: int = 4,
    notch: float | None = None,
    glide: float | None = None,
    align: float | None = None,
) -> np.ndarray:
    """``frames`` of the stream's positions under ``control`` ("plain", "orientation" or "position") with
    ``pose`` (one of `HELD_POSES` or `REACHES`), blended ``hop`` frames apart, through the hop's notch at pole
    ``notch``, with the controls' glide at pole ``glide`` and their alignment at share ``align`` (None: the
    paper's blend and controls alone)."""
    engine = Engine(model, motion, hop=hop, cache=False, notch=notch, glide=glide, align=align)
    if control == "orientation":
        engine.set_orientation(pose[0], euler=pose[1], enc=10, int=10)
    else:
        engine.set_iterations(enc=1, int=0)
    if control == "position":
        windows = len(engine.index_for(pose[0]))  # a ControlError where the skeleton has no such joint, as set_orientation's
        hand = motion.skeleton.index(pose[0])
        # the paper's reach: the measure (#16) judges the model's own answer to the latent difference
        engine.set_reach(
            pose[0], target=motion.positions()[:, hand].mean(0) + pose[1], png=min(20, windows), sca=1.0, method="paper"
        )
    return engine.render(frames).positions


def judged_clips(motions: list[Motion]) -> list[Motion]:
    """The clips a model's motion is judged on: its dance clips, or its first two."""
    return [m for m in motions if "dance" in m.source] or motions[:2]


def alignment_frames(motion: Motion) -> int:
    """How many frames of each stream `alignment_for` measures on ``motion``: its length within `ALIGNMENT_FRAMES`."""
    return min(max(motion.n_frames, ALIGNMENT_FRAMES[0]), ALIGNMENT_FRAMES[1])


def controls_tremor(model: Model, motions: list[Motion], align: float | None) -> dict:
    """Per clip, the mean acceleration over `HELD_POSES` and over `REACHES` as the engine plays them (notch and
    glide) with the alignment at ``align``, as ratios to the recording's, over `alignment_frames`; the poses
    that the skeleton has no joint for are left out."""
    figures = {}
    for motion in motions:
        frames = alignment_frames(motion)
        for control, poses in (("orientation", HELD_POSES), ("position", REACHES)):
            ratios = []
            for pose in poses:
                try:
                    positions = controlled_stream(
                        model, motion, frames, control, pose, notch=Engine.NOTCH, glide=Engine.GLIDE, align=align
                    )
                except ControlError:  # no such joint on this skeleton
                    continue
                ratios.append(smoothness(positions, motion)["acceleration_ratio"])
            if ratios:
                figures.setdefault(motion.source, {})[control] = round(float(np.mean(ratios)), 3)
    return figures


def alignment_cost_s(model: Model, motions: list[Motion]) -> float:
    """About how long `alignment_for` takes at most (every share of `ALIGN_SHARES` tried): a stream of each
    control 20 and 200 frames long, the quicker of two tries each (after one to warm up), timed on the
    first clip judged and scaled to the measure's streams and frames. ``model`` need only be of the
    trained one's size (its weights do not change the time)."""
    clips = judged_clips(motions)
    costs = []
    for control, poses in (("orientation", HELD_POSES), ("position", REACHES)):

        def took(frames):
            began = time.perf_counter()
            controlled_stream(model, clips[0], frames, control, poses[0], notch=Engine.NOTCH, glide=Engine.GLIDE, align=0.5)
            return time.perf_counter() - began

        try:
            took(4)
        except ControlError:  # no such joint on this skeleton: the measure leaves the control out
            continue
        short, long = (min(took(frames), took(frames)) for frames in (20, 200))
        per_frame = max(long - short, 0.0) / 180
        costs.append((max(short - 20 * per_frame, 0.0), per_frame, len(poses)))
    passes = 1 + len(ALIGN_SHARES)
    return passes * sum(streams * (start + alignment_frames(m) * per_frame) for m in clips for start, per_frame, streams in costs)


def worst_tremor(figures: dict) -> float:
    """The largest of `controls_tremor`'s figures (0 where it measured none)."""
    return max((v for clip in figures.values() for v in clip.values()), default=0.0)


def alignment_for(model: Model, motions: list[Motion]) -> dict:
    """The card's ``engine`` section for ``model``, trained on ``motions``: whether its body trembles under a
    held joint or a reach on the clips it is judged on (`controls_tremor` beyond `TREMBLES`), and if so the
    least of `ALIGN_SHARES` that steadies it (`Engine`'s ``align``), with what each share tried measures.

    The alignment damps the dance's own motion under a control too, so a model that does not tremble plays
    without it (docs/results.md, *The alignment, by the model*)."""
    clips = judged_clips(motions)
    section = {
        "measured_on": [m.source for m in clips],
        "frames": [alignment_frames(m) for m in clips],
        "trembles_beyond": TREMBLES,
        "acceleration_ratio": controls_tremor(model, clips, None),
        "align": None,
    }
    if worst_tremor(section["acceleration_ratio"]) > TREMBLES:
        section["aligned_acceleration_ratio"] = {}
        for share in ALIGN_SHARES:
            section["align"], figures = share, controls_tremor(model, clips, share)
            section["aligned_acceleration_ratio"][str(share)] = figures
            if worst_tremor(figures) <= TREMBLES:
                break
    return section
