"""The grip reach from step to step (docs/design.md §5): the body's passage to the recorded pose that the
gripping reaches ask for (`step.grip_pose`), and each limb's hold on its target (`limb.put_limb_end`).
One per engine; only its stepping thread calls it."""

from __future__ import annotations

import numpy as np

from . import step as maths
from .controls import Controls
from .limb import limb_chain, put_limb_end

__all__ = ["Grip"]


class Grip:
    """Where the gripping reaches hold the body and how firmly each limb holds, carried from step to step."""

    #: the pole by which a gripping reach's limb and body let go, step by step: as the engine's glide
    LET_GO = 0.6

    #: the steps in which the body passes to the recorded pose asked for (`posed`): in a straight line, so
    #: that it is done in 0.24 s where a pole's tail took half a second, and no faster at the start
    #: (docs/results.md, *The grip's window*)
    PASSAGE = 3

    #: the steps in which a limb takes hold of its target (`gripped`), in a straight ramp: slower than the
    #: body comes, so that the arm turns mostly once the body is there, and done within 0.64 s
    TAKE_HOLD = 8

    def __init__(self, latent_dim: int):
        self._limbs: dict[int, tuple] = {}  # each gripping (or let-go) reach and how firmly it holds
        self._pose: np.ndarray | None = None  # the encoding the gripping reaches hold the body at
        self._passage: tuple | None = None  # from which encoding, to which pose asked, steps taken
        self._pull = np.zeros(latent_dim)  # what the body's pose moves the step's encoding by

    def posed(self, c: Controls, indices: dict, plain: np.ndarray) -> np.ndarray:
        """What the gripping reaches move the step's encoding by: toward the recorded pose they ask for (sca
        of the way from the plain encoding), in a straight line from where the body was when that pose was
        first asked, done in `PASSAGE` steps, so that the body passes from one pose to the next as the
        target moves; let go, what it moved by fades by `LET_GO` a step. The engine adds it outside the
        glide, which would let the dance's own motion pass over the pose, and the alignment."""
        asked = maths.grip_pose(c, indices)
        if asked is None:
            self._pose = self._passage = None
            self._pull = self.LET_GO * self._pull
            return self._pull
        pose, share = asked
        if self._passage is None or not np.array_equal(self._passage[1], pose):
            self._passage = (plain + self._pull if self._pose is None else self._pose, pose, 0)
        start, _, taken = self._passage
        self._passage = (start, pose, taken + 1)
        way = min(1.0, (taken + 1) / self.PASSAGE)
        self._pose = (1 - way) * start + way * (plain + share * (pose - plain))
        self._pull = self._pose - plain
        return self._pull

    def gripped(self, c: Controls, rotations: np.ndarray, skeleton) -> tuple[np.ndarray, tuple]:
        """The stream's frames with the limb of each gripping reach (a hand's or a foot's) turned onto its
        target by a weight that moves to ``sca`` (within [0, 1]) by 1 / `TAKE_HOLD` a step from the step the
        reach began, and falls by the pole `LET_GO` toward the last target when it is let go (a limb dropped
        at once jumped half a metre in a frame), or pushed away (a negative sca, which leaves the moving to
        the latent difference: `Reach.by_difference`). Returned with what it did to each limb
        (`Grips.limbs`)."""
        gripping = {r.point: r for r in c.reaches if not r.by_difference}
        holds, limbs = {}, []
        for point in {**self._limbs, **gripping}:
            chain = limb_chain(skeleton, point)
            reach, before = self._limbs.get(point, (None, 0.0))
            reach = gripping.get(point, reach)
            if point in gripping:
                weight = before + np.clip(min(reach.sca, 1.0) - before, -1 / self.TAKE_HOLD, 1 / self.TAKE_HOLD)
            else:
                weight = self.LET_GO * before
            if chain is None or (point not in gripping and weight < 0.01):
                continue  # no limb to grip with, or let go
            ramp = np.linspace(before, weight, len(rotations) + 1)[1:]  # frame by frame: the hand never jumps at a step's edge
            rotations = put_limb_end(rotations, skeleton, point, chain, reach.target, ramp)
            holds[point] = reach, weight
            limbs.append((reach, chain, ramp))
        self._limbs = holds
        return rotations, tuple(limbs)
