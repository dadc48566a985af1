"""Offline performances: run the engine with fixed controls as fast as possible, and measure them.

The metrics compare the controlled stream with the plain autoencoded stream over the same frames
(the same model, recording and playhead, no controls), which is what the controls are responsible for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ControlError
from .engine import Engine, Frames
from .model_file import Model
from .motion import FPS, Motion
from .quat import quat_angle

__all__ = ["Orient", "ReachTarget", "perform", "stream_motion"]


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
    """Joint position control for a performance (see `Engine.set_reach`)."""

    joint: str
    target: tuple[float, float, float]
    png: int = 20
    sca: float = 1.0


def _render(model, motion, n_frames, frames_range, hop, orient=None, reach=None) -> tuple[Frames, Engine]:
    engine = Engine(model, motion, hop=hop)
    engine.set_playhead(start=frames_range[0], stop=frames_range[1], increment=hop)
    if orient is not None:
        engine.set_orientation(orient.joint, euler=orient.euler, order=orient.order, enc=orient.enc, int=orient.int)
    if reach is not None:
        engine.set_reach(reach.joint, reach.target, png=reach.png, sca=reach.sca)
    return engine.render(n_frames), engine


def stream_motion(frames: Frames, recording: Motion, hop: int) -> Motion:
    """The generated frames as a `Motion`, the root kept on the vertical axis at the recording's height."""
    steps = np.arange(len(frames)) // hop
    heads = frames.playhead + steps * hop + np.arange(len(frames)) % hop  # recording frame of each output frame
    root = np.zeros((len(frames), 3))
    root[:, 1] = recording.root_positions[np.clip(heads, 0, recording.n_frames - 1), 1]
    return Motion(recording.skeleton, frames.rotations, root, FPS, f"performance on {recording.source}", "cm")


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
    return {"acceleration_ratio": acceleration(positions) / acceleration(looped),
            "hop_band_ratio": hop_band_share(positions, hop) / hop_band_share(looped, hop)}


def perform(model: Model, motion: Motion, seconds: float | None = None, frames_range=None,
            orient: Orient | None = None, reach: ReachTarget | None = None, hop: int = 4):
    """Render a performance; return ``(Motion, metrics)``.

    ``metrics`` holds ``frames``, ``step_ms_p50``, ``step_ms_p99``, ``deviation_cm`` (mean per-point
    distance from the plain stream), and when orienting ``orientation_error_deg`` (controlled joint vs
    the set orientation), when reaching ``target_distance_cm`` and ``baseline_distance_cm`` (the joint's
    mean distance to the target with the control, and in the plain stream).
    """
    a, b = frames_range or (0, motion.n_frames)
    n_frames = int(round((seconds if seconds is not None else (b - a) / FPS) * FPS))
    if n_frames < 1:
        raise ControlError(f"a performance needs at least one frame, got {seconds} s")

    out, engine = _render(model, motion, n_frames, (a, b), hop, orient, reach)
    plain, _ = _render(model, motion, n_frames, (a, b), hop)
    times = np.array(engine.step_times_ms)
    metrics = {
        "frames": int(len(out)),
        "seconds": len(out) / FPS,
        "step_ms_p50": float(np.percentile(times, 50)),
        "step_ms_p99": float(np.percentile(times, 99)),
        "deviation_cm": float(np.linalg.norm(out.positions - plain.positions, axis=-1).mean()),
    }
    if orient is not None:
        joint = motion.skeleton.index(orient.joint)
        q = engine.controls.orientation.quat
        metrics["orientation_error_deg"] = float(np.degrees(quat_angle(out.rotations[:, joint], q)).mean())
        metrics["baseline_orientation_error_deg"] = float(np.degrees(quat_angle(plain.rotations[:, joint], q)).mean())
    if reach is not None:
        point = motion.skeleton.index(reach.joint)
        target = np.asarray(reach.target, dtype=np.float64)
        metrics["target_distance_cm"] = float(np.linalg.norm(out.positions[:, point] - target, axis=-1).mean())
        metrics["baseline_distance_cm"] = float(np.linalg.norm(plain.positions[:, point] - target, axis=-1).mean())
    return stream_motion(out, motion, hop), metrics
