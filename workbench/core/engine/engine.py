"""The real-time engine (docs/design.md §3–5): playhead → autoencoding with controls → blended stream.

Each step takes the window at the playhead, runs the step's maths on it (`core/engine/step.py`: joint orientation
control, joint position control), adds latent navigation, glides what these add to one plain encoding
from step to step, while a joint is held or reaching aligns the decoded sequence with the stream by a
share of what the controls add to their disagreement (for a model that trembles under them), and blends
it into the output stream, which yields ``hop`` new frames; a notch at the hop frequency takes out the
blend's wobble. Controls are checked by `core/engine/controls.py`, replaced whole under a lock and read once per
step, so a change made from another thread (a widget, the sensor, OSC, MIDI) takes effect at the next
step and is never half-applied. The live clock is `core/engine/live_clock.py`.
"""

from __future__ import annotations

import copy
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import ClockError, ControlError
from ..fk import forward_kinematics
from ..model.trained import Model
from ..motion.blend import HopNotch, StreamBlender
from ..motion.motion import Motion
from ..motion.skeleton import Skeleton
from ..problems import Callbacks
from . import step as maths
from .controls import Controls, Reach
from .grip import Grip
from .limb import put_limb_end
from .live_clock import LiveClock
from .store import ControlStore

__all__ = ["Engine", "Frames", "Grips"]


@dataclass(frozen=True)
class Grips:
    """What a step's grip did (`Grip.gripped`), kept so that the live clock can grip each frame again onto
    the targets of the moment it leaves (`Frames.as_it_leaves`): ``ungripped (H, J, 4)`` the step's frames
    before the grip; ``limbs`` each gripping (or letting go) reach, its limb's chain and its weight a frame."""

    skeleton: Skeleton
    ungripped: np.ndarray
    limbs: tuple[tuple[Reach, tuple[int, int], np.ndarray], ...]


@dataclass(frozen=True)
class Frames:
    """The frames one step adds to the stream.

    ``rotations (H, J, 4)`` local unit quaternions; ``positions (H, P, 3)`` cm relative to the root,
    world axes; ``first`` the stream index of the first of them; ``playhead`` the recording frame the
    step's window started at; ``controls`` the controls the step used; ``step_ms`` how long it took;
    ``grips`` what its grip did (None where no limb grips).
    """

    first: int
    rotations: np.ndarray
    positions: np.ndarray
    playhead: int
    controls: Controls
    step_ms: float
    grips: Grips | None = None

    def __len__(self):
        return len(self.rotations)

    def as_it_leaves(self, k: int, controls: Controls) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``k`` (rotations, positions) as the live clock sends it under ``controls``: where a gripping
        reach's target has moved since the step (a camera or a drag moves it at every picture), the limb is
        gripped onto the target of now, by the step's own weight, so that the hand answers at the next frame
        rather than at the next step, up to a hop later (docs/results.md, *The hand with the ball*). A reach
        let go since keeps its last target (the next steps let it go)."""
        grips = self.grips
        if grips is None:  # most frames: nothing to look up
            return self.rotations[k], self.positions[k]
        now = {r.point: r for r in controls.reaches if not r.by_difference}
        if all(now.get(reach.point, reach) is reach for reach, _, _ in grips.limbs):
            return self.rotations[k], self.positions[k]
        rotations, skeleton = grips.ungripped[k : k + 1], grips.skeleton
        for reach, chain, ramp in grips.limbs:
            target = now.get(reach.point, reach).target
            rotations = put_limb_end(rotations, skeleton, reach.point, chain, target, ramp[k : k + 1])
        return rotations[0], forward_kinematics(rotations, skeleton.offsets, skeleton.parents)[0]

    @classmethod
    def join(cls, steps: list["Frames"], n_frames: int | None = None) -> "Frames":
        """Several steps' frames as one (the first ``n_frames`` of them)."""
        return cls(
            steps[0].first,
            np.concatenate([s.rotations for s in steps])[:n_frames],
            np.concatenate([s.positions for s in steps])[:n_frames],
            steps[0].playhead,
            steps[-1].controls,
            float(sum(s.step_ms for s in steps)),
        )


class Engine(ControlStore):
    """The dancer: a model, a recording, controls, and the blended output stream.

    Parameters
    ----------
    model : Model
        The trained model that encodes and decodes the windows (`load_model`).
    motion : Motion
        The recording the playhead moves through (`load_motion`): on the model's skeleton (else a
        `SkeletonError`), at least one window long (else a `ControlError`).
    hop : int
        Frames each step adds to the stream, between 1 and the model's window length: the windows start
        this far apart, and the notch takes out the wobble at this period.
    seed : int
        Seed of the latent random walk, so that a run can be replayed.
    cache : bool
        Keep the reach's KD-tree index of the recording on disk, so that the next engine on the same
        model and recording does not build it again.
    notch : float or None
        Pole of the notch at the hop frequency after the blender (`HopNotch`), in [0, 1); None blends as
        the paper does.
    glide : float or None
        Pole by which what the controls add to each window's plain encoding is low-passed from step to
        step (`step.glide`), in [0, 1); None applies the paper's controls alone.
    align : float, None or "model"
        The share in [0, 1) by which each sequence decoded while a joint is held or reaching is aligned
        with the stream (`step.align`); None blends as the paper does; ``"model"``, the default, takes the
        model card's (`puppeteer train` gives it to a model that trembles under its controls, and none to
        one that does not: the alignment damps the dance's own motion under a control as well;
        docs/results.md).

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

    def __init__(
        self,
        model: Model,
        motion: Motion,
        hop: int = 4,
        seed: int = 0,
        cache: bool = True,
        notch: float | None = NOTCH,
        glide: float | None = GLIDE,
        align: float | None | str = "model",
    ):
        if isinstance(align, str):
            if align != "model":
                raise ControlError(f"the alignment's share must be a number in [0, 1), None or 'model', got {align!r}")
            align = model.align
        for name, pole in (("glide's pole", glide), ("alignment's share", align)):
            if pole is not None and not 0 <= pole < 1:
                raise ControlError(f"the {name} must be in [0, 1) or None, got {pole}")
        super().__init__(model, motion, hop, cache)
        self.seed, self.notch, self.glide, self.align = seed, notch, glide, align
        self._blender = StreamBlender(self.seq_len, hop)
        self._plain_blender: StreamBlender | None = None  # the plain stream, while a joint is held or reaching (step.align)
        self._notch = HopNotch(hop, notch)
        self._emitted = 0
        self._walk = np.zeros(model.config.latent_dim)
        self._added = np.zeros(model.config.latent_dim)  # what the controls add, glided (step.glide)
        self._grip = Grip(model.config.latent_dim)
        self._rng = np.random.default_rng(seed)
        self._codec = model.codec
        self.step_times_ms: deque[float] = deque(maxlen=10_000)
        self.steps = 0
        self.max_step_ms = 0.0
        self.late_frames = 0  # live frames that left more than one 20 ms slot after their time
        #: told ``(index, rotations (J, 4), positions (P, 3))`` for every live frame, on the clock's thread
        self.listeners = Callbacks(self.problems)
        #: told ``(frames, motion)`` after every step, live or offline, on the stepping thread
        self.step_listeners = Callbacks(self.problems)
        self._clock = LiveClock(self)
        #: the recording frame the latest step's window started at
        self.playhead_frame = 0

    # ---- stepping ----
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
            raise ClockError(
                "the live clock is stepping this engine: stop it (engine.stop()) before stepping or rendering offline"
            )
        c, motion, indices, start = self._next_window()
        window = motion.rotations[start : start + self.seq_len]
        z = maths.encode(self._codec, c, window)
        needed = self.glide is not None or self.align is not None or not all(r.by_difference for r in c.reaches)
        plain = maths.plain_encoding(self._codec, c, window, z) if needed else None
        shift = maths.reach_shift(c, indices, window, motion.skeleton) + self._navigation(c)
        if self.glide is None:
            z = z + shift
        else:
            z, self._added = maths.glide(plain, z, shift, self._added, self.glide)
        z = z + self._grip.posed(c, indices, plain)
        sequence = maths.decode(self._codec, c, z, motion.skeleton)
        if self.align is not None:
            sequence = self._aligned(c, sequence, plain)
        blended = self._notch(self._blender.push(sequence))
        rotations, limbs = self._grip.gripped(c, blended, motion.skeleton)
        positions = forward_kinematics(rotations, motion.skeleton.offsets, motion.skeleton.parents)
        self.playhead_frame = start
        ms = (time.perf_counter() - began) * 1e3
        self.step_times_ms.append(ms)
        self.steps += 1
        self.max_step_ms = max(self.max_step_ms, ms)
        grips = Grips(motion.skeleton, blended, limbs) if limbs else None
        frames = Frames(self._emitted, rotations, positions, start, c, ms, grips)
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

    def held(self, pose) -> Frames:
        """One hop of ``pose`` (rotations, positions; None: the recording's first) again, numbered on: what
        the live clock plays in place of a step that failed."""
        if pose is None:
            rotations = self.motion.rotations[0]
            pose = rotations, forward_kinematics(rotations, self.motion.skeleton.offsets, self.motion.skeleton.parents)
        first, self._emitted = self._emitted, self._emitted + self.hop
        return Frames(
            first,
            np.repeat(pose[0][None], self.hop, 0),
            np.repeat(pose[1][None], self.hop, 0),
            self.playhead_frame,
            self._controls,
            0.0,
        )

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
