"""The person in front of a camera as puppeteer (docs/design.md §7b): tracked landmarks → a control.

A pose tracker (in the page, or any program through OSC) gives, for each person it sees, the 17 COCO
keypoints (`KEYPOINTS`) as x, y in pixels (y down, as the picture is) and a confidence. One of the
person's joints steers one of the dancer's, the way the wearable sensor does:

- ``mode="position"``: the joint's place relative to its anchor (a wrist's or an elbow's to the shoulder,
  an ankle's to the hip), in units of the person's own size (shoulder width or torso length) times the
  dancer's, is the dancer's joint's target, around the dancer's same anchor: joint position control.
- ``mode="orientation"``: the direction of the bone that ends at the joint (the upper arm for an elbow,
  the forearm for a wrist, the thigh for a knee, the shin for an ankle) turns the dancer's same bone that
  way: joint orientation control of the joint at its start.

The picture is flat: what it shows is the person's up and sideways, and the steered joint keeps the depth
of the dancer's anchor. Mirrored, the dancer is your mirror image (your right hand moves its left, to its
left as you move yours to your right); not, it moves as you do. "Set neutral" takes the person's pose now
as the dancer's usual one. A joint not seen (below ``min_score``, out of the picture) lets the control go
after ``release_after`` seconds, as a lost sensor does, and takes hold again when it is back; among
several people the one tracked stays the one nearest where it was.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ControlError
from ..fk import forward_kinematics_with_rotations
from ..quat import quat_between, quat_conj, quat_mul, quat_rotate

__all__ = ["KEYPOINTS", "CameraPuppeteer", "OneEuro", "as_keypoints", "landmarks_from_motion"]

#: the COCO keypoints, in the order trackers (MoveNet, PoseNet, BlazePose's first 17 by name) give them
KEYPOINTS = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)
#: a steering keypoint's role: (its anchor, the start of the bone ending at it), by side-less name
ROLES = {"wrist": ("shoulder", "elbow"), "elbow": ("shoulder", "shoulder"), "ankle": ("hip", "knee"), "knee": ("hip", "hip")}
#: the dancer's alias (`Skeleton.aliases`) for a keypoint's side-less name
DANCER = {"shoulder": "shoulder", "elbow": "elbow", "wrist": "hand", "hip": "hip", "knee": "knee", "ankle": "foot"}
MODES = ("position", "orientation")
UP = np.array([0.0, 1.0, 0.0])
#: s: frames closer together than this steer only by the newest of them (a tracker gives 30 to 60 a second)
MIN_INTERVAL = 1 / 120
#: the smoothing a camera starts with (`OneEuro`'s ``steady_hz`` and ``quick``), the panel's sliders too; at
#: quick 0.02 a swing of the wrist crossed half its way one tracked picture late (docs/results.md)
STEADY_HZ, QUICK = 1.0, 0.05
SCALES = ("shoulders", "torso")


def _side(name: str) -> tuple[str, str]:
    side, _, part = name.partition("_")
    return side, part


def as_keypoints(person) -> np.ndarray:
    """One person's keypoints as a (17, 3) array of x, y (pixels) and score; a mapping by `KEYPOINTS` name
    (missing ones unseen), an array of 17 × (x, y, score) or those 51 numbers in a row. Not finite: unseen
    (score 0)."""
    if isinstance(person, dict):
        unknown = sorted(set(person) - set(KEYPOINTS))
        if unknown:
            raise ControlError(f"landmarks: unknown keypoint {unknown[0]!r}; the keypoints are {', '.join(KEYPOINTS)}")
        points = np.zeros((len(KEYPOINTS), 3))
        points[:, :2] = np.nan
        for name, value in person.items():
            points[KEYPOINTS.index(name)] = _point(value, name)
    else:
        points = np.array(person, dtype=float)
        if points.shape == (3 * len(KEYPOINTS),):
            points = points.reshape(len(KEYPOINTS), 3)
        if points.shape != (len(KEYPOINTS), 3):
            raise ControlError(f"landmarks: expected 17 keypoints of (x, y, score), got an array of shape {points.shape}")
    unseen = ~np.isfinite(points).all(axis=1)
    points[unseen] = (np.nan, np.nan, 0.0)
    return points


def _point(value, name: str) -> np.ndarray:
    try:
        point = np.array(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ControlError(f"landmarks: {name} must be (x, y, score), got {value!r}") from None
    return point


class OneEuro:
    """The One Euro filter (Casiez, Roussel and Vogel, CHI 2012) on a vector: steady when the input is
    still (``steady_hz``: the cutoff then), quick when it moves (``quick``: how much the cutoff rises per
    unit of speed, here cm/s)."""

    def __init__(self, steady_hz: float = 1.0, quick: float = 0.05, derivative_hz: float = 1.0):
        if not (steady_hz > 0 and quick >= 0 and derivative_hz > 0):
            raise ControlError(f"smoothing: steady_hz and derivative_hz must be > 0 and quick ≥ 0, got {steady_hz}, {quick}")
        self.steady_hz, self.quick, self.derivative_hz = steady_hz, quick, derivative_hz
        self.reset()

    def reset(self) -> None:
        self._value = self._speed = self._time = None

    @staticmethod
    def _share(cutoff_hz: float, dt: float) -> float:
        return 1.0 / (1.0 + 1.0 / (2 * math.pi * cutoff_hz * dt))

    def __call__(self, value, t: float) -> np.ndarray:
        value = np.asarray(value, dtype=float)
        if self._value is None:
            self._value, self._speed, self._time = value, np.zeros_like(value), t
            return value
        dt = t - self._time
        if dt <= 0:
            return self._value
        speed = (value - self._value) / dt
        self._speed = self._speed + self._share(self.derivative_hz, dt) * (speed - self._speed)
        cutoff = self.steady_hz + self.quick * float(np.linalg.norm(self._speed))
        self._value = self._value + self._share(cutoff, dt) * (value - self._value)
        self._time = t
        return self._value


def _mean_rotation(quats: np.ndarray) -> np.ndarray:
    """The usual one of a rotation's values over time (their mean on one hemisphere, normalised)."""
    quats = quats * np.where(quats @ quats[0] < 0, -1.0, 1.0)[:, None]
    mean = quats.mean(axis=0)
    return mean / np.linalg.norm(mean)


@dataclass(frozen=True)
class Sighting:
    """What one frame of landmarks gave: the steered control's value (a target in cm or a local rotation),
    or None with ``why`` it was not seen."""

    value: np.ndarray | None
    why: str = ""


class CameraPuppeteer:
    """Landmarks in, the dancer's control out: ``on_landmarks(people, t)`` for every frame the tracker
    gives (the page, OSC, a test); ``check(now)`` lets go of a joint not seen for ``release_after`` s
    (the panel calls it on a timer, as the sensor's watchdog runs). ``status`` says what it does now.

    ``person_joint`` steers ``dancer_joint`` (None: the same limb, of the other side when mirrored; in
    orientation mode the joint at the start of the bone). ``png`` and ``sca`` start the reach (position
    mode); what a panel sets later stays. ``scale_by`` "shoulders" or "torso": the size by which the
    person's offsets are the dancer's. ``steady_hz``, ``quick``: the One Euro smoothing (`OneEuro`;
    ``steady_hz`` None: none).
    """

    def __init__(
        self,
        engine,
        person_joint: str = "right_wrist",
        dancer_joint: str | None = None,
        mode: str = "position",
        mirror: bool = True,
        scale_by: str = "shoulders",
        png: int | None = None,
        sca: float = 1.0,
        min_score: float = 0.3,
        release_after: float = 1.5,
        steady_hz: float | None = STEADY_HZ,
        quick: float = QUICK,
    ):
        side, part = _side(person_joint)
        if person_joint not in KEYPOINTS or part not in ROLES:
            steering = ", ".join(f"{s}_{p}" for s in ("right", "left") for p in ROLES)
            raise ControlError(f"person_joint {person_joint!r} cannot steer; one of: {steering}")
        if mode not in MODES or scale_by not in SCALES:
            raise ControlError(f"mode must be one of {MODES} and scale_by one of {SCALES}, got {mode!r}, {scale_by!r}")
        if not (0.0 <= min_score <= 1.0 and release_after > 0):
            raise ControlError(f"min_score must be in [0, 1] and release_after > 0 s, got {min_score!r}, {release_after!r}")
        self.engine, self.mode, self.mirror, self.scale_by = engine, mode, mirror, scale_by
        self.png, self.sca, self.min_score, self.release_after = png, sca, min_score, release_after
        self.person_joint = person_joint
        anchor, start = ROLES[part]
        self._anchor = KEYPOINTS.index(f"{side}_{anchor}")
        self._start = KEYPOINTS.index(f"{side}_{start}")
        self._joint = KEYPOINTS.index(person_joint)
        dancer_side = {"right": "left", "left": "right"}[side] if mirror else side
        steered = part if mode == "position" else start
        self.dancer_joint = dancer_joint or f"{dancer_side}_{DANCER[steered]}"
        self.smoothing = OneEuro(steady_hz, quick) if steady_hz is not None else None
        self._lock = threading.Lock()
        self._dancer = self._measure_dancer(part)
        self.neutral: np.ndarray | None = None  # the person's offset (dancer cm) taken as the dancer's usual one
        self._offset: np.ndarray | None = None  # the last frame's offset, in the dancer's cm, before smoothing
        self.holding = False
        self.last_seen = self.last_time = None
        self.tracked: np.ndarray | None = None  # where the tracked person's shoulders' middle was last (pixels)
        self.frames = self.dropped = 0
        self._pending = self._steered_at = None  # the newest frame not steered by yet; when the last one was
        self.latest: np.ndarray | None = None  # the control's last value: a target (cm) or a local rotation
        self.status = "waiting for the first landmarks"

    def _measure_dancer(self, part: str) -> dict:
        """The dancer in its recording (medians, cm relative to the root): its anchor, its sizes, the way
        it faces (the picture's sideways is its right, whichever way its recording faces) and, for
        orientation, the steered bone and the usual rotations of its joint and of the joint's parent."""
        motion = self.engine.motion
        skeleton = motion.skeleton
        positions = np.median(motion.positions(), axis=0)

        def at(alias):
            return positions[skeleton.index(alias)]

        side = self.dancer_joint.split("_")[0]
        anchor = f"{side}_{DANCER[ROLES[part][0]]}"
        across = at("right_hip") - at("left_hip")
        right = across - across[1] * UP  # level
        dancer = {
            "shoulders": float(np.linalg.norm(at("left_shoulder") - at("right_shoulder"))),
            "torso": float(np.linalg.norm((at("left_shoulder") + at("right_shoulder") - at("left_hip") - at("right_hip")) / 2)),
            "right": right / np.linalg.norm(right),
        }
        if self.mode == "position":
            return {**dancer, "anchor": at(anchor), "usual": at(self.dancer_joint) - at(anchor)}
        joint = skeleton.index(self.dancer_joint)
        if joint >= skeleton.n_joints:
            raise ControlError(f"dancer_joint {self.dancer_joint!r} is an end site: it has no orientation to hold")
        _, world = forward_kinematics_with_rotations(motion.rotations, skeleton.offsets, skeleton.parents)
        parent = skeleton.parents[joint]
        return {
            **dancer,
            "bone": skeleton.offsets[skeleton.index(f"{side}_{DANCER[part]}")],
            "usual": _mean_rotation(motion.rotations[:, joint]),
            "parent": _mean_rotation(world[:, parent]) if parent >= 0 else np.array([1.0, 0.0, 0.0, 0.0]),
        }

    # ---- the frames ----
    def on_landmarks(self, people, t: float | None = None) -> None:
        """One frame of the tracker: ``people`` a list of persons (`as_keypoints`; an (N, 17, 3) array too), or
        one person; ``t`` its time in seconds (the tracker's clock; None: now). A frame older than the last
        is dropped; one within `MIN_INTERVAL` of the last it steered waits, replaced by any newer one, for
        the next frame after that interval or `check` (a flood costs the dancer nothing)."""
        t = time.monotonic() if t is None else float(t)
        persons = self._persons(people)
        with self._lock:
            if self.last_time is not None and t <= self.last_time:
                self.dropped += 1
                return
            self.last_time, self.frames = t, self.frames + 1
            if self._pending is not None:
                self.dropped += 1  # superseded by this one
            self._pending = (persons, t)
            if self._steered_at is None or t - self._steered_at >= MIN_INTERVAL:
                self._take_pending()

    def check(self, now: float | None = None) -> None:
        """Steer by a frame that waited, and let go if the joint has not been seen for ``release_after`` s
        (no frames at all, too)."""
        with self._lock:
            if self._pending is not None:
                self._take_pending()
            self._release_if_lost(time.monotonic() if now is None else now)

    def set_neutral(self) -> None:
        """Take the person's pose now as the dancer's usual one (the steered joint where it usually is)."""
        with self._lock:
            if self._offset is None:
                raise ControlError(f"set neutral: the {self.person_joint.replace('_', ' ')} is not seen now")
            self.neutral = self._offset.copy()
            self._reset_smoothing()

    def stop(self) -> None:
        """Let the steered joint go and stop steering."""
        with self._lock:
            self._let_go("stopped")

    # ---- inside ----
    def _take_pending(self) -> None:
        persons, t = self._pending
        self._pending, self._steered_at = None, t
        sighting = self._sight(persons)
        if sighting.value is None:
            self.status = sighting.why if self.holding else f"let go: {sighting.why}"
            self._release_if_lost(t, sighting.why)
            return
        self.last_seen = t
        self.latest = self._smoothed(sighting.value, t)
        self._steer(self.latest)

    @staticmethod
    def _persons(people) -> list[np.ndarray]:
        """A list of persons, from a list (or an (N, 17, 3) array) of them, or from one person."""
        if isinstance(people, np.ndarray) and people.ndim == 3:
            people = list(people)
        elif not isinstance(people, list) or (people and np.ndim(people[0]) == 0 and not isinstance(people[0], dict)):
            people = [people]  # one person: a mapping, an array, or 51 numbers
        return [as_keypoints(p) for p in people]

    def _seen(self, person: np.ndarray, *indices) -> bool:
        return all(person[i, 2] >= self.min_score for i in indices)

    def _sight(self, persons: list[np.ndarray]) -> Sighting:
        name = self.person_joint.replace("_", " ")
        sizes = (KEYPOINTS.index("left_shoulder"), KEYPOINTS.index("right_shoulder"))
        body = sizes + ((KEYPOINTS.index("left_hip"), KEYPOINTS.index("right_hip")) if self.scale_by == "torso" else ())
        candidates = [p for p in persons if self._seen(p, *body)]
        if not candidates:
            return Sighting(
                None, "no one seen (shoulders in the picture?)" if not persons else f"the person's {self.scale_by} are not seen"
            )
        middles = [p[list(sizes), :2].mean(axis=0) for p in candidates]
        if self.tracked is not None:  # the person tracked stays the one nearest where it was
            k = int(np.argmin([np.linalg.norm(m - self.tracked) for m in middles]))
        else:  # else the largest in the picture (the nearest the camera)
            k = int(np.argmax([np.linalg.norm(p[sizes[0], :2] - p[sizes[1], :2]) for p in candidates]))
        person, self.tracked = candidates[k], middles[k]
        if not self._seen(person, self._joint, self._anchor, self._start):
            self._offset = None
            return Sighting(None, f"the {name} is not seen (out of the picture or hidden)")
        if self.scale_by == "shoulders":
            size = np.linalg.norm(person[sizes[0], :2] - person[sizes[1], :2])
        else:
            size = np.linalg.norm(person[list(sizes), :2].mean(axis=0) - person[list(body[2:]), :2].mean(axis=0))
        if not size > 1e-6:
            return Sighting(None, f"the person's {self.scale_by} are not apart in the picture")
        origin = self._anchor if self.mode == "position" else self._start
        dx, dy = (person[self._joint, :2] - person[origin, :2]) / size * self._dancer[self.scale_by]
        # the picture's up and its sideways (the person's right is the picture's left), no depth
        self._offset = -dy * UP + (dx if self.mirror else -dx) * self._dancer["right"]
        self.status = f"following the {name}"
        return Sighting(self._offset)

    def _smoothed(self, offset: np.ndarray, t: float) -> np.ndarray:
        """The control's value from a person's offset: a target (cm) or the steered joint's local rotation."""
        offset = self.smoothing(offset, t) if self.smoothing is not None else offset
        if self.mode == "position":
            shift = offset if self.neutral is None else self._dancer["usual"] + offset - self.neutral
            return self._dancer["anchor"] + shift
        if np.linalg.norm(offset) < 1e-6:
            return self.latest if self.latest is not None else self._dancer["usual"]
        into_parent = quat_conj(self._dancer["parent"])  # the parent as it usually is
        direction = quat_rotate(into_parent, offset)
        if self.neutral is None:  # the rest pose's bone turned onto the person's
            return quat_between(self._dancer["bone"], direction)
        turned = quat_mul(quat_between(quat_rotate(into_parent, self.neutral), direction), self._dancer["usual"])
        return turned / np.linalg.norm(turned)

    def _steer(self, value: np.ndarray) -> None:
        if self.mode == "position":
            new = all(r.name != self.dancer_joint for r in self.engine.controls.reaches)  # else keep what a panel set
            self.engine.set_reach(self.dancer_joint, tuple(value), png=self.png if new else None, sca=self.sca if new else None)
        else:
            self.engine.set_orientation(self.dancer_joint, quat=value)
        self.holding = True

    def _release_if_lost(self, now: float, why: str | None = None) -> None:
        if self.holding and (self.last_seen is None or now - self.last_seen > self.release_after):
            unseen = f"the {self.person_joint.replace('_', ' ')} not seen for {now - (self.last_seen or now):.1f} s"
            self._let_go(f"let go: {why or unseen}")

    def _let_go(self, why: str) -> None:
        if self.holding:
            if self.mode == "position":
                self.engine.clear_reach(self.dancer_joint)
            else:
                self.engine.clear_orientation()
        self.holding, self.status = False, why
        self._reset_smoothing()

    def _reset_smoothing(self) -> None:
        if self.smoothing is not None:
            self.smoothing.reset()


def landmarks_from_motion(motion, width: int = 640, height: int = 480, fill: float = 0.8) -> np.ndarray:
    """What a camera in front of ``motion``'s dancer would track: its keypoints (F, 17, 3) in pixels, the
    whole recording ``fill`` of the picture's height, the head's points at the head; a keypoint the
    skeleton has no joint for is unseen. The camera faces the dancer (the way its hips usually face, so
    its left is the picture's right) and pans with it, keeping it in the picture."""
    skeleton = motion.skeleton
    positions = motion.positions()
    usual = np.median(positions, axis=0)
    across = usual[skeleton.index("left_hip")] - usual[skeleton.index("right_hip")]
    left = (across - across[1] * UP) / np.linalg.norm(across - across[1] * UP)  # the picture's right
    up = positions[..., 1] + motion.root_positions[:, None, 1]
    low, high = up.min(), up.max()
    scale = fill * height / max(high - low, 1e-6)
    out = np.zeros((motion.n_frames, len(KEYPOINTS), 3))
    out[..., :2] = np.nan
    for k, name in enumerate(KEYPOINTS):
        side, part = _side(name)
        alias = f"{side}_{DANCER[part]}" if part in DANCER else "head"
        if alias not in skeleton.aliases:
            continue
        point = skeleton.index(alias)
        x = width / 2 + scale * (positions[:, point] @ left)
        y = height / 2 - scale * (up[:, point] - (low + high) / 2)
        out[:, k] = np.stack([x, y, np.ones(len(x))], axis=1)
    return out
