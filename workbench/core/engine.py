"""The real-time engine (docs/design.md §3–5): playhead → autoencoding with controls → blended stream.

Each step takes the window at the playhead, runs the step's maths on it (`core/step.py`: joint orientation
control, joint position control), adds latent navigation, glides what these add to one plain encoding
from step to step, while a joint is held or reaching aligns the decoded sequence with the stream by a
share of what the controls add to their disagreement (for a model that trembles under them), and blends
it into the output stream, which yields ``hop`` new frames; a notch at the hop frequency takes out the
blend's wobble. Controls are checked by `core/controls.py`, replaced whole under a lock and read once per
step, so a change made from another thread (a widget, the sensor, OSC, MIDI) takes effect at the next
step and is never half-applied. The live clock is `core/live_clock.py`.
"""

from __future__ import annotations

import copy
import threading
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from .blend import HopNotch, StreamBlender
from .callbacks import Callbacks
from . import step as maths
from .controls import (DEFAULT_PNG, Controls, Orientation, Playhead, Reach, checked_iterations, checked_offset,
                       checked_playhead, checked_reach, checked_walk, orientation_quat)
from .errors import ClockError, ControlError, SkeletonError
from .fk import forward_kinematics
from .index import LatentIndex
from .limb import limb_chain, put_limb_end
from .live_clock import LiveClock
from .model_file import Model, check_motion_fits
from .motion import Motion
from .problems import Problems

__all__ = ["Engine", "Frames"]


@dataclass(frozen=True)
class Frames:
    """The frames one step adds to the stream.

    ``rotations (H, J, 4)`` local unit quaternions; ``positions (H, P, 3)`` cm relative to the root,
    world axes; ``first`` the stream index of the first of them; ``playhead`` the recording frame the
    step's window started at; ``controls`` the controls the step used; ``step_ms`` how long it took.
    """

    first: int
    rotations: np.ndarray
    positions: np.ndarray
    playhead: int
    controls: Controls
    step_ms: float

    def __len__(self):
        return len(self.rotations)

    @classmethod
    def join(cls, steps: list["Frames"], n_frames: int | None = None) -> "Frames":
        """Several steps' frames as one (the first ``n_frames`` of them)."""
        return cls(steps[0].first, np.concatenate([s.rotations for s in steps])[:n_frames],
                   np.concatenate([s.positions for s in steps])[:n_frames], steps[0].playhead,
                   steps[-1].controls, float(sum(s.step_ms for s in steps)))


class Engine:
    """The dancer: a model, a recording, controls, and the blended output stream.

    Examples
    --------
    >>> import workbench as wb
    >>> engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))
    >>> engine.set_orientation("right_shoulder", euler=(0, 0, -120), enc=5, int=5)
    >>> frames = engine.step()
    >>> frames.rotations.shape
    (4, 13, 4)
    """

    #: the mean-reversion of the latent random walk per step, so that it wanders but stays near the prior
    WALK_DECAY = 0.98

    #: the pole of the notch at the hop frequency after the blender (`HopNotch`; None: the paper's blend alone)
    NOTCH = 0.75

    #: the pole of the controls' glide: what the controls add to one plain pass's encoding, low-passed from
    #: step to step (`step.glide`; about 0.16 s to settle; None: the paper's controls alone)
    GLIDE = 0.6

    #: the pole by which a gripping reach takes hold of its target, step by step (`_gripped`): as the glide's
    GRIP = 0.6

    def __init__(self, model: Model, motion: Motion, hop: int = 4, seed: int = 0, cache: bool = True, notch: float | None = NOTCH,
                 glide: float | None = GLIDE, align: float | None | str = "model"):
        # align: a share in [0, 1) by which each sequence decoded while a joint is held or reaching is aligned
        # with the stream (`step.align`); None blends as the paper does; "model", the default, takes the
        # model card's (`puppeteer train` gives it to a model that trembles under its controls, and none to
        # one that does not: the alignment damps the dance's own motion under a control as well; docs/results.md)
        if isinstance(align, str):
            if align != "model":
                raise ValueError(f"the alignment's share must be a number in [0, 1), None or 'model', got {align!r}")
            align = model.align
        for name, pole in (("glide's pole", glide), ("alignment's share", align)):
            if pole is not None and not 0 <= pole < 1:
                raise ValueError(f"the {name} must be in [0, 1) or None, got {pole}")
        self.model, self.hop, self.cache, self.seed, self.notch, self.glide, self.align = model, hop, cache, seed, notch, glide, align
        self.seq_len = model.config.seq_len
        self._check_motion(motion)
        self.motion = motion
        self._lock = threading.Lock()  # guards the controls, the recording, the indices and the playhead position
        self._controls = Controls(Playhead(0, motion.n_frames, hop, True))
        self._indices: dict[int, LatentIndex] = {}
        self._index_lock = threading.Lock()
        self._blender = StreamBlender(self.seq_len, hop)
        self._plain_blender: StreamBlender | None = None  # the plain stream, while a joint is held or reaching (step.align)
        self._notch = HopNotch(hop, notch)
        self._position = 0
        self._emitted = 0
        self._walk = np.zeros(model.config.latent_dim)
        self._added = np.zeros(model.config.latent_dim)  # what the controls add, glided (step.glide)
        self._grips: dict[int, float] = {}  # how firmly each gripping reach holds its target (_gripped)
        self._rng = np.random.default_rng(seed)
        self._codec = model.codec
        self.step_times_ms: deque[float] = deque(maxlen=10_000)
        self.steps = 0
        self.max_step_ms = 0.0
        self.late_frames = 0  # live frames that left more than one 20 ms slot after their time
        #: what failed in a listener, a watcher or a live step, the latest per place (the dancer goes on)
        self.problems = Problems()
        #: told ``(controls)`` after every change of the controls
        self.watchers = Callbacks(self.problems)
        #: told ``(index, rotations (J, 4), positions (P, 3))`` for every live frame, on the clock's thread
        self.listeners = Callbacks(self.problems)
        #: told ``(frames, motion)`` after every step, live or offline, on the stepping thread
        self.step_listeners = Callbacks(self.problems)
        self._clock = LiveClock(self)
        #: the recording frame the latest step's window started at
        self.playhead_frame = 0

    # ---- controls: each setter validates first, then swaps the whole Controls under the lock ----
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
        self._swap(lambda c: {"playhead": checked_playhead(c.playhead, self.motion.n_frames, self.seq_len, start, stop, increment, loop)})

    def set_motion(self, motion: Motion) -> None:
        """Play another recording (clip) of the model's skeleton; the playhead spans it whole and the
        stream blends on without a break. Position control is kept and its index rebuilt for the clip."""
        self._check_motion(motion)
        with self._index_lock:
            indices = {point: LatentIndex(self.model, motion, index.joint, cache=self.cache) for point, index in self._indices.items()}
            with self._lock:
                self.motion, self._indices = motion, indices
                p = self._controls.playhead
                self._controls = controls = replace(self._controls, playhead=Playhead(0, motion.n_frames, p.increment if abs(p.increment) <= motion.n_frames else self.hop, p.loop))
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

    def set_orientation(self, joint: str, euler=None, order: str = "XYZ", quat=None, enc: int | None = None, int: int | None = None) -> None:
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

    def set_reach(self, joint: str, target=None, png: int | None = None, sca: float | None = None, method: str | None = None) -> None:
        """Pull ``joint`` toward ``target`` (x, y, z) cm relative to the root; docs/design.md §5.

        ``png`` nearest windows are averaged around the current and the target position; their latent
        difference, times ``sca`` (±`MAX_SCA`), is added to the step's encoding. With ``method="grip"``
        (the default) a hand or a foot then takes hold of the target (`core/limb.py`); ``"paper"`` is the
        paper's method alone (`REACH_METHODS`). Several joints may reach at once. What is left out stays as
        the joint's reach has it (a new reach: the grip, sca 1, png `DEFAULT_PNG`'s for its method; a target
        is needed), merged under the lock, so that a sensor moving the target and a person changing sca at
        the same moment both keep what they set.
        """
        point = self._joint(joint)
        windows = len(self.index_for(joint))  # built (or loaded) before any step uses it
        target, png, sca, method = checked_reach(target, png, sca, windows, method)

        def update(c: Controls) -> dict:
            old = next((r for r in c.reaches if r.point == point), None)
            if old is None and target is None:
                raise ControlError(f"{joint} is not reaching yet: give it a target (x, y, z) cm")
            how = method if method is not None else old.method if old is not None else "grip"
            reach = Reach(point, joint, old.target if target is None else target,
                          png if png is not None else old.png if old is not None else min(DEFAULT_PNG[how], windows),
                          sca if sca is not None else old.sca if old is not None else 1.0, how)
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
            changes = {**checked_iterations(current, state["enc"], state["int"]),
                       "playhead": checked_playhead(current.playhead, self.motion.n_frames, self.seq_len, p["start"], p["stop"], p["increment"], p["loop"]),
                       "orientation": None if o is None else Orientation(self._joint(o["joint"], joint_only=True), o["joint"],
                                                                          orientation_quat(None, "XYZ", o["quat"])),
                       # a record of before the grip has no method: it was the paper's, and replays as it was
                       "reaches": tuple(self._checked_reach(r["joint"], r["target"], r["png"], r["sca"], r.get("method", "paper"))
                                        for r in state["reaches"]),
                       "random_walk": checked_walk(state["random_walk"]),
                       "latent_offset": checked_offset(state["latent_offset"], self.model.config.latent_dim)}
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

    # ---- stepping ----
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

    def _navigation(self, c: Controls) -> np.ndarray:
        """What latent navigation adds this step: the fixed offset and the random walk (which moves on)."""
        if c.random_walk > 0:
            self._walk = self.WALK_DECAY * self._walk + c.random_walk * self._rng.standard_normal(len(self._walk))
        else:
            self._walk *= self.WALK_DECAY
        return self._walk if c.latent_offset is None else self._walk + c.latent_offset

    def step(self) -> Frames:
        """Compute the next ``hop`` frames of the stream."""
        began = time.perf_counter()
        if self._clock.stepping_elsewhere():
            raise ClockError("the live clock is stepping this engine: stop it (engine.stop()) before stepping or rendering offline")
        with self._lock:  # one consistent snapshot: controls, recording, indices and where the playhead is
            c, motion, indices = self._controls, self.motion, self._indices
            start = self._window_start(c.playhead)
            self._advance(c.playhead, start)
        window = motion.rotations[start : start + self.seq_len]
        z = maths.encode(self._codec, c, window)
        plain = None if self.glide is None and self.align is None else maths.plain_encoding(self._codec, c, window, z)
        shift = maths.reach_shift(c, indices, window, motion.skeleton) + self._navigation(c)
        if self.glide is None:
            z = z + shift
        else:
            z, self._added = maths.glide(plain, z, shift, self._added, self.glide)
        sequence = maths.decode(self._codec, c, z)
        if self.align is not None:
            sequence = self._aligned(c, sequence, plain)
        rotations = self._gripped(c, self._notch(self._blender.push(sequence)), motion.skeleton)
        positions = forward_kinematics(rotations, motion.skeleton.offsets, motion.skeleton.parents)
        self.playhead_frame = start
        ms = (time.perf_counter() - began) * 1e3
        self.step_times_ms.append(ms)
        self.steps += 1
        self.max_step_ms = max(self.max_step_ms, ms)
        frames = Frames(self._emitted, rotations, positions, start, c, ms)
        self._emitted += len(rotations)
        self.step_listeners(frames, motion)
        return frames

    def _aligned(self, c: Controls, sequence: np.ndarray, plain: np.ndarray) -> np.ndarray:
        """``sequence`` aligned with the stream (`step.align`) while a joint is held or reaching; the plain
        stream is followed beside the output from the step that begins (the output's stream until then) to
        the step it ends, when the sequences pass as they are again."""
        if not c.steering:
            self._plain_blender = None
            return sequence
        if self._plain_blender is None:
            self._plain_blender = copy.deepcopy(self._blender)
        plain_sequence = self._codec.decode(plain).astype(np.float64)
        sequence = maths.align(sequence, plain_sequence, self._blender, self._plain_blender, self.align, c)
        self._plain_blender.push(plain_sequence)
        return sequence

    def _gripped(self, c: Controls, rotations: np.ndarray, skeleton) -> np.ndarray:
        """The stream's frames with the limb of each gripping reach (a hand's or a foot's) turned onto its target
        (`limb.put_limb_end`) by a weight that rises to ``sca`` (within [0, 1]) from the step the reach began,
        so that the limb takes hold within a few steps; a negative sca leaves the moving away to the model."""
        grips = {}
        for r in c.reaches:
            chain = limb_chain(skeleton, r.point) if r.method == "grip" else None
            if chain is None:
                continue
            before = self._grips.get(r.point, 0.0)
            grips[r.point] = weight = self.GRIP * before + (1 - self.GRIP) * min(max(r.sca, 0.0), 1.0)
            ramp = np.linspace(before, weight, len(rotations) + 1)[1:]  # frame by frame: the hand never jumps at a step's edge
            rotations = put_limb_end(rotations, skeleton, r.point, chain, r.target, ramp)
        self._grips = grips
        return rotations

    def held(self, pose) -> Frames:
        """One hop of ``pose`` (rotations, positions; None: the recording's first) again, numbered on: what
        the live clock plays in place of a step that failed."""
        if pose is None:
            rotations = self.motion.rotations[0]
            pose = rotations, forward_kinematics(rotations, self.motion.skeleton.offsets, self.motion.skeleton.parents)
        first, self._emitted = self._emitted, self._emitted + self.hop
        return Frames(first, np.repeat(pose[0][None], self.hop, 0), np.repeat(pose[1][None], self.hop, 0),
                      self.playhead_frame, self._controls, 0.0)

    def render(self, n_frames: int) -> Frames:
        """Run as fast as possible and return the next ``n_frames`` frames of the stream together."""
        return Frames.join([self.step() for _ in range(-(-n_frames // self.hop))], n_frames)

    # ---- live: a 50 fps clock, fed by a stepper thread (live_clock.py) ----
    def add_listener(self, callback) -> None:
        """Call ``callback(index, rotations (J, 4), positions (P, 3))`` for every frame, live, at 50 fps."""
        self.listeners.add(callback)

    def remove_listener(self, callback) -> None:
        self.listeners.remove(callback)

    def add_step_listener(self, callback) -> None:
        """Call ``callback(frames, motion)`` after every step (live or offline), on the stepping thread."""
        self.step_listeners.add(callback)

    def remove_step_listener(self, callback) -> None:
        self.step_listeners.remove(callback)

    @property
    def running(self) -> bool:
        return self._clock.running

    def start(self) -> None:
        """Start the live clock (one frame every 20 ms) and the stepper that keeps it fed; returns at once."""
        self._clock.start()

    def stop(self) -> None:
        """Stop the live clock and the stepper and wait for their threads."""
        self._clock.stop()
