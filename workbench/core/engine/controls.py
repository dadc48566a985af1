"""What the user can hold the dancer by: validated, immutable control values for the engine.

Each control is a frozen dataclass checked when it is made, so that bad input fails at the call that
gave it and a running engine only ever sees complete, valid controls (docs/design.md §4–5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ControlError
from ..quat import quat_from_euler

__all__ = [
    "ControlError",
    "Orientation",
    "Reach",
    "Playhead",
    "Controls",
    "orientation_quat",
    "check_whole",
    "check_number",
    "check_vector",
    "checked_playhead",
    "checked_iterations",
    "checked_reach",
    "checked_walk",
    "checked_offset",
    "MAX_ITERATIONS",
    "MAX_SCA",
    "MAX_WALK",
    "REACH_METHODS",
    "DEFAULT_PNG",
]

#: the most autoencoding passes per step the engine accepts (the paper goes to 10)
MAX_ITERATIONS = 100
#: how far sca may go either way: the paper's finding is about what happens within ±1 and beyond it
MAX_SCA = 3.0
#: the largest step of the latent random walk
MAX_WALK = 10.0


def check_vector(name, values, size) -> np.ndarray:
    """``values`` as a float array of ``size`` finite numbers, else a `ControlError` naming it."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (size,) or not np.isfinite(arr).all():
        raise ControlError(f"{name} must be {size} finite numbers, got {values!r}")
    return arr


def check_whole(name, value, low, high) -> int:
    """``value`` as an int if it is a whole number in [low, high], else a `ControlError` naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise ControlError(f"{name} must be a whole number from {low} to {high}, got {value!r}")
    return int(value)


def check_number(name, value, low, high) -> float:
    """``value`` as a float if it is a finite number in [low, high], else a `ControlError` naming it."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not (np.isfinite(value) and low <= value <= high)
    ):
        raise ControlError(f"{name} must be a number from {low} to {high}, got {value!r}")
    return float(value)


def orientation_quat(euler=None, order: str = "XYZ", quat=None) -> np.ndarray:
    """A unit quaternion from Euler angles (degrees, in ``order``) or from a quaternion (w, x, y, z)."""
    if (euler is None) == (quat is None):
        raise ControlError("give the orientation as euler=(a, b, c) degrees or as quat=(w, x, y, z), one of them")
    if quat is not None:
        q = check_vector("quat", quat, 4)
        norm = np.linalg.norm(q)
        if norm < 1e-9:
            raise ControlError(f"quat must not be zero-length, got {quat!r}")
        return q / norm
    angles = check_vector("euler", euler, len(order) if isinstance(order, str) and order else 3)
    try:
        return quat_from_euler(angles, order)
    except ValueError as exc:
        raise ControlError(str(exc)) from None


@dataclass(frozen=True)
class Orientation:
    """Joint orientation control: ``joint`` (a rotating joint's index) held at ``quat`` (local)."""

    joint: int
    name: str
    quat: np.ndarray


@dataclass(frozen=True)
class LookAt:
    """A look-at: ``joint`` (the neck, say) turned in every frame so that the way the body faces at rest
    (``forward``, a unit vector in the joint's own frame) points from it at ``target`` (cm, relative to the
    root, world axes)."""

    joint: int
    name: str
    target: np.ndarray
    forward: np.ndarray


#: how a joint reaches (`Reach.method`), in the words the panel shows: the workbench's grip, which puts the
#: joint there, and the paper's latent difference alone, which the paper's experiments run
REACH_METHODS = {
    "grip": "the body takes a pose the dancer was recorded in with that hand or foot there, and the arm or leg takes hold",
    "paper": "the paper's method: the latent difference alone moves the body toward the target",
}
#: a new reach's png by method: the grip's body takes the pose of one recorded window near the target, the
#: most like the recording (docs/results.md, *The reach*), and its limb gets the joint there; the paper's 20
DEFAULT_PNG = {"grip": 1, "paper": 20}


@dataclass(frozen=True)
class Reach:
    """Joint position control: ``point`` pulled toward ``target`` (cm, relative to the root), by ``method``
    (one of `REACH_METHODS`: ``"grip"``, the default, or ``"paper"``)."""

    point: int
    name: str
    target: np.ndarray
    png: int
    sca: float
    method: str = "grip"

    @property
    def by_difference(self) -> bool:
        """Whether the paper's latent difference moves the body (`step.reach_shift`): the paper's method, and
        a grip pushed away (a negative sca); else the body takes a recorded pose (`step.grip_pose`)."""
        return self.method == "paper" or self.sca < 0


@dataclass(frozen=True)
class Playhead:
    """Where in the recording the engine reads: frames ``[start, stop)``, ``increment`` per step."""

    start: int
    stop: int
    increment: int
    loop: bool = True


@dataclass(frozen=True)
class Controls:
    """Everything a step reads, replaced whole: a change is never half-applied."""

    playhead: Playhead
    enc: int = 1  # autoencoding passes per step
    overwrite: int | None = None  # the paper's int: passes before which a held joint is set again; None: enc
    orientation: Orientation | None = None
    reaches: tuple[Reach, ...] = ()
    latent_offset: np.ndarray | None = None
    random_walk: float = 0.0  # step size of the latent random walk, 0: off
    look_at: LookAt | None = None

    @property
    def int(self) -> int:
        """The int in effect: ``overwrite``, or enc when it was never set."""
        return self.enc if self.overwrite is None else self.overwrite

    @property
    def held_throughout(self) -> bool:
        """Whether a joint is held at int = enc: written into every pass, and so set in every frame of the output."""
        return self.orientation is not None and self.int >= self.enc

    @property
    def steering(self) -> bool:
        """Whether a joint is held (written into at least one pass) or reaching by the latent difference: what
        the engine's alignment acts under (iterative autoencoding and latent navigation alone are the dance's
        own wandering; a grip's body is a recorded pose, which the alignment would pull away from it)."""
        return (self.orientation is not None and self.int > 0) or any(r.by_difference for r in self.reaches)

    def to_dict(self) -> dict:
        """Plain JSON-able values (OSC's /workbench/controls, session files); `Engine.apply` reads them back."""
        p, o = self.playhead, self.orientation
        return {
            "playhead": {"start": p.start, "stop": p.stop, "increment": p.increment, "loop": p.loop},
            "enc": self.enc,
            "int": self.overwrite,
            "orientation": None if o is None else {"joint": o.name, "quat": [float(v) for v in o.quat]},
            "reaches": [
                {"joint": r.name, "target": [float(v) for v in r.target], "png": r.png, "sca": r.sca, "method": r.method}
                for r in self.reaches
            ],
            "latent_offset": None if self.latent_offset is None else [float(v) for v in self.latent_offset],
            "random_walk": self.random_walk,
            "look_at": None if self.look_at is None else {"joint": self.look_at.name, "target": self.look_at.target.tolist()},
        }


# ---- each control's checks, once: the engine's setters and `Engine.apply` both call these ----
def checked_playhead(p: Playhead, n_frames: int, seq_len: int, start=None, stop=None, increment=None, loop=None) -> Playhead:
    """``p`` with what is given changed: a range of at least one window within the recording, an increment
    of at most the range either way."""
    start = check_whole("playhead start", p.start if start is None else start, 0, n_frames - seq_len)
    stop = check_whole("playhead stop", p.stop if stop is None else stop, start + seq_len, n_frames)
    span = stop - start
    increment = check_whole("playhead increment", p.increment if increment is None else increment, -span, span)
    return Playhead(start, stop, increment, p.loop if loop is None else bool(loop))


def checked_iterations(c: Controls, enc=None, overwrite=None) -> dict:
    """The ``enc`` and ``overwrite`` (the paper's int) fields with what is given changed; int ≤ enc."""
    enc = c.enc if enc is None else check_whole("enc", enc, 1, MAX_ITERATIONS)
    overwrite = c.overwrite if overwrite is None else check_whole("int", overwrite, 0, MAX_ITERATIONS)
    if overwrite is not None and overwrite > enc:
        raise ControlError(f"int ({overwrite}) must not exceed enc ({enc})")
    return {"enc": enc, "overwrite": overwrite}


def checked_reach(target, png, sca, windows: int, method=None) -> tuple:
    """A reach's ``(target, png, sca, method)`` checked, each left None where it was not given; png at most
    the recording's ``windows``."""
    if method is not None and method not in REACH_METHODS:
        raise ControlError(f"the reach's method must be one of {', '.join(map(repr, REACH_METHODS))}, got {method!r}")
    return (
        None if target is None else check_vector("target (x, y, z) cm", target, 3),
        None if png is None else check_whole("png (neighbours, at most the recording's windows)", png, 1, windows),
        None if sca is None else check_number("sca", sca, -MAX_SCA, MAX_SCA),
        method,
    )


def checked_look_at(target) -> np.ndarray:
    return check_vector("look-at target (x, y, z) cm", target, 3)


def checked_walk(step) -> float:
    return check_number("random walk step", step, 0.0, MAX_WALK)


def checked_offset(offset, size: int) -> np.ndarray | None:
    return None if offset is None else check_vector("latent offset", offset, size)
