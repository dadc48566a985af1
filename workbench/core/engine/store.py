"""The engine's controls as one value (docs/design.md, Threads): `ControlStore` holds the recording, the
controls, the reaches' indices and where the playhead is, and every setter checks first, then swaps the
whole `Controls` under one lock, so that a change from another thread (a widget, the sensor, OSC, MIDI)
is never half-applied and a step reads one snapshot of them all (`ControlStore._next_window`).
"""

from __future__ import annotations

import threading
from dataclasses import replace

from ..errors import ControlError, SkeletonError
from ..model.trained import Model, check_motion_fits
from ..motion.motion import Motion
from ..problems import Callbacks, Problems
from . import step as maths
from .controls import (
    DEFAULT_PNG,
    Controls,
    LookAt,
    Orientation,
    Playhead,
    Reach,
    checked_iterations,
    checked_look_at,
    checked_offset,
    checked_playhead,
    checked_reach,
    checked_walk,
    orientation_quat,
)
from .index import LatentIndex

__all__ = ["ControlStore"]


class ControlStore:
    """The controls of a dancer of ``model`` playing ``motion``: their setters, their watchers and the
    playhead's position; the `Engine` that steps under them is one."""

    def __init__(self, model: Model, motion: Motion, hop: int, cache: bool):
        self.model, self.hop, self.cache = model, hop, cache
        self.seq_len = model.config.seq_len
        self._check_motion(motion)
        self.motion = motion
        self._lock = threading.Lock()  # guards the controls, the recording, the indices and the playhead position
        self._controls = Controls(Playhead(0, motion.n_frames, hop, True))
        self._indices: dict[int, LatentIndex] = {}
        self._index_lock = threading.Lock()
        self._position = 0
        #: what failed in a listener, a watcher or a live step, the latest per place (the dancer goes on)
        self.problems = Problems()
        #: told ``(controls)`` after every change of the controls
        self.watchers = Callbacks(self.problems)

    @property
    def controls(self) -> Controls:
        return self._controls

    def _swap(self, update) -> None:
        """Replace the controls by ``update(current)`` (a dict of changes), read and written under the lock,
        so that checks across fields (int ≤ enc) and edits of the reach list hold against other threads."""
        with self._lock:
            self._controls = controls = replace(self._controls, **update(self._controls))
        self.watchers(controls)

    def watch(self, callback) -> None:
        """Call ``callback(controls)`` after every change of the controls, on the thread that made it, so
        that every view of a control (widget, OSC, sensor panel) shows what the engine really uses; a
        widget hands it on to the kernel's thread (docs/design.md, Threads)."""
        self.watchers.add(callback)

    def unwatch(self, callback) -> None:
        self.watchers.remove(callback)

    def set_playhead(self, start=None, stop=None, increment=None, loop=None) -> None:
        """Read frames ``[start, stop)`` of the recording, moving ``increment`` frames per step."""
        self._swap(
            lambda c: {"playhead": checked_playhead(c.playhead, self.motion.n_frames, self.seq_len, start, stop, increment, loop)}
        )

    def set_motion(self, motion: Motion) -> None:
        """Play another recording (clip) of the model's skeleton; the playhead spans it whole and the
        stream blends on without a break. Position control is kept and its index rebuilt for the clip."""
        self._check_motion(motion)
        with self._index_lock:
            indices = {
                point: LatentIndex(self.model, motion, index.joint, cache=self.cache) for point, index in self._indices.items()
            }
            with self._lock:
                self.motion, self._indices = motion, indices
                p = self._controls.playhead
                self._controls = controls = replace(
                    self._controls,
                    playhead=Playhead(
                        0, motion.n_frames, p.increment if abs(p.increment) <= motion.n_frames else self.hop, p.loop
                    ),
                )
                self._position = 0
        self.watchers(controls)

    def _check_motion(self, motion: Motion) -> None:
        check_motion_fits(self.model.skeleton, motion)
        if motion.n_frames < self.seq_len:
            raise ControlError(f"{motion.source}: {motion.n_frames} frames, fewer than one window of {self.seq_len}")

    def set_iterations(self, enc: int | None = None, int: int | None = None) -> None:
        """Autoencoding passes per step (the paper's enc, with or without orientation control) and how many
        of them set the held joint again (int, 0 ≤ int ≤ enc; kept while no joint is held); either may be
        left as it is."""
        self._swap(lambda c: checked_iterations(c, enc, int))

    def set_orientation(
        self, joint: str, euler=None, order: str = "XYZ", quat=None, enc: int | None = None, int: int | None = None
    ) -> None:
        """Hold ``joint``'s local orientation (Euler degrees in ``order``, or a quaternion); docs/design.md §4.

        The window is autoencoded ``enc`` times and the joint overwritten in the input of each of the first
        ``int`` passes (0 ≤ int ≤ enc): at int = enc the output holds the set orientation, at int < enc the
        free passes pull it back toward what fits the motion, at int = 0 it is iterative autoencoding
        alone. Left out, enc and int stay as they are (int is enc until it is set).
        """
        index = self._joint(joint, joint_only=True)
        q = orientation_quat(euler, order, quat)
        self._swap(lambda c: {**checked_iterations(c, enc, int), "orientation": Orientation(index, joint, q)})

    def clear_orientation(self) -> None:
        self._swap(lambda c: {"orientation": None})

    def index_for(self, joint: str) -> LatentIndex:
        """The KD-tree index for ``joint`` on this recording (built once, cached on disk)."""
        point = self._joint(joint)
        with self._index_lock:  # several threads asking at once (widgets, OSC, the sensor): built once
            if point not in self._indices:
                self._indices[point] = LatentIndex(self.model, self.motion, joint, cache=self.cache)
            return self._indices[point]

    def index_ready(self, joint: str) -> bool:
        """Whether ``joint``'s index is built (if not, the first `set_reach` on it builds it: seconds)."""
        return self._joint(joint) in self._indices

    def set_reach(
        self, joint: str, target=None, png: int | None = None, sca: float | None = None, method: str | None = None
    ) -> None:
        """Pull ``joint`` toward ``target`` (x, y, z) cm relative to the root; docs/design.md §5.

        With ``method="grip"`` (the default) the body takes the pose of the ``png`` recorded windows near the
        target that the model draws best with the joint there (`LatentIndex.grip_encoding`), ``sca`` (within
        [0, 1]) of the way, and a hand or a foot then takes
        hold of it (`core/engine/limb.py`). ``"paper"`` is the paper's method (`REACH_METHODS`): the ``png``
        nearest windows are averaged around the current and the target position, and their latent
        difference, times ``sca`` (±`MAX_SCA`), is added to the step's encoding. Several joints may reach at
        once. What is left out stays as the joint's reach has it (a new reach: the grip, sca 1, png
        `DEFAULT_PNG`'s for its method; a target is needed), merged under the lock, so that a sensor moving
        the target and a person changing sca at the same moment both keep what they set.
        """
        point = self._joint(joint)
        windows = len(self.index_for(joint))  # built (or loaded) before any step uses it
        target, png, sca, method = checked_reach(target, png, sca, windows, method)

        def update(c: Controls) -> dict:
            old = next((r for r in c.reaches if r.point == point), None)
            if old is None and target is None:
                raise ControlError(f"{joint} is not reaching yet: give it a target (x, y, z) cm")
            how = method if method is not None else old.method if old is not None else "grip"
            reach = Reach(
                point,
                joint,
                old.target if target is None else target,
                png if png is not None else old.png if old is not None else min(DEFAULT_PNG[how], windows),
                sca if sca is not None else old.sca if old is not None else 1.0,
                how,
            )
            return {"reaches": tuple(r for r in c.reaches if r.point != point) + (reach,)}

        self._swap(update)

    def clear_reach(self, joint: str | None = None) -> None:
        """Release one joint's position control, or all of them."""
        point = None if joint is None else self._joint(joint)
        self._swap(lambda c: {"reaches": tuple(r for r in c.reaches if point is not None and r.point != point)})

    def set_latent_offset(self, offset) -> None:
        """Add a fixed vector to every step's encoding (Granular Dance's latent navigation); None: off."""
        offset = checked_offset(offset, self.model.config.latent_dim)
        self._swap(lambda c: {"latent_offset": offset})

    def set_look_at(self, target, joint: str = "neck") -> None:
        """Turn ``joint`` (the neck, and the head with it) toward ``target`` (x, y, z) cm relative to the root,
        in every frame; the rest of the body dances on."""
        look_at = self._look_at(joint, target)
        self._swap(lambda c: {"look_at": look_at})

    def clear_look_at(self) -> None:
        self._swap(lambda c: {"look_at": None})

    def _look_at(self, joint: str, target) -> LookAt:
        point = self._joint(joint, joint_only=True)
        return LookAt(point, joint, checked_look_at(target), maths.rest_facing(self.motion.skeleton))

    def set_random_walk(self, step: float) -> None:
        """A latent random walk of this step size per engine step (0: off, and the walk returns home)."""
        step = checked_walk(step)
        self._swap(lambda c: {"random_walk": step})

    def apply(self, state: dict) -> None:
        """Set every control from `Controls.to_dict` values (a session file's), each through its setter so
        that bad values are refused with the usual errors; applied whole, never half."""
        try:
            p, o = state["playhead"], state["orientation"]
            with self._lock:
                current = self._controls
            changes = {
                **checked_iterations(current, state["enc"], state["int"]),
                "playhead": checked_playhead(
                    current.playhead, self.motion.n_frames, self.seq_len, p["start"], p["stop"], p["increment"], p["loop"]
                ),
                "orientation": None
                if o is None
                else Orientation(self._joint(o["joint"], joint_only=True), o["joint"], orientation_quat(None, "XYZ", o["quat"])),
                # a record of before the grip has no method: it was the paper's, and replays as it was
                "reaches": tuple(
                    self._checked_reach(r["joint"], r["target"], r["png"], r["sca"], r.get("method", "paper"))
                    for r in state["reaches"]
                ),
                "random_walk": checked_walk(state["random_walk"]),
                "latent_offset": checked_offset(state["latent_offset"], self.model.config.latent_dim),
                # a record of before the look-at has none
                "look_at": None if state.get("look_at") is None else self._look_at(**state["look_at"]),
            }
        except (KeyError, TypeError) as exc:
            raise ControlError(f"not a controls record: {exc!r} missing or of the wrong type") from None
        self._swap(lambda c: changes)

    def _checked_reach(self, joint: str, target, png, sca, method) -> Reach:
        """A whole `Reach` from a record, every field given (its joint's index built or loaded on the way)."""
        point = self._joint(joint)
        values = checked_reach(target, png, sca, len(self.index_for(joint)), method)
        if any(v is None for v in values):
            raise ControlError(f"a reach of {joint} needs its target, png and sca, got {target!r}, {png!r}, {sca!r}")
        return Reach(point, joint, *values)

    def _joint(self, name: str, joint_only: bool = False) -> int:
        try:
            return self.motion.skeleton.index(name, joint_only=joint_only)
        except SkeletonError as exc:
            raise ControlError(str(exc)) from None

    # ---- the playhead ----
    def _next_window(self):
        """One consistent snapshot for a step: the controls, the recording, the indices and the window's first
        frame; the playhead moves on by its increment (looping, or held at the end)."""
        with self._lock:
            c, motion, indices = self._controls, self.motion, self._indices
            start = self._window_start(c.playhead)
            self._advance(c.playhead, start)
        return c, motion, indices, start

    def _window_start(self, p: Playhead) -> int:
        last = p.stop - self.seq_len
        return min(max(self._position, p.start), last)

    def _advance(self, p: Playhead, start: int) -> None:
        nxt = start + p.increment
        last = p.stop - self.seq_len
        span = last - p.start + 1
        if p.start <= nxt <= last:
            self._position = nxt
        elif p.loop:
            self._position = p.start + (nxt - p.start) % span
        else:
            self._position = min(max(nxt, p.start), last)
