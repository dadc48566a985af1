"""The 3D dancer view: the stick figure, the recording as a ghost, the controls, the instrument's filters.

An engine listener packs every frame (50 fps, on the engine's clock) and sends them ``chunk_frames`` at
a time as one binary message (see ``js/view.js`` for the layout); the browser plays them out on its own
50 fps clock a little behind their arrival, because messages reach it in bursts. Drawn in
the browser with three.js, bundled at build time, so the view needs nothing from outside hosts.
"""

from __future__ import annotations

import anywidget
import ipywidgets as widgets
import numpy as np
import traitlets

from ..core.instrument import ModalBank
from ..core.quat import quat_mul
from .common import STATIC

__all__ = ["DancerView"]

NO_BOX = np.full(8, np.nan, dtype=np.float32)


def _turn_x_onto(v: np.ndarray) -> np.ndarray:
    """The shortest rotation (w, x, y, z) that turns +X onto the direction ``v``."""
    v = v / np.linalg.norm(v)
    w = 1.0 + v[0]
    if w < 1e-8:  # v points along −X: half a turn about +Y
        return np.array([0.0, 0.0, 1.0, 0.0])
    q = np.array([w, 0.0, -v[2], v[1]])  # (1 + x·v, x × v)
    return q / np.linalg.norm(q)


class DancerView(anywidget.AnyWidget):
    """The dancer drawn live from an `Engine` (and, optionally, the filters of an `Instrument`).

    The orientation-controlled joint's bone is shown as an elongated red box, each position-control
    target as a red ball, and every filter as a small ball that lights up while a joint excites it.
    It takes the width it is given and keeps the aspect of ``width`` : ``height``.
    """

    what = "the 3D view"

    _esm = STATIC / "view.js"
    frames = traitlets.Bytes(b"").tag(sync=True)
    delay_ms = traitlets.Float(100.0).tag(sync=True)  # how far behind arrival the page plays the frames
    bones = traitlets.List(traitlets.Int()).tag(sync=True)
    n_points = traitlets.Int(0).tag(sync=True)
    filters = traitlets.List(traitlets.Float()).tag(sync=True)
    floor_y = traitlets.Float(-90.0).tag(sync=True)
    ghost_offset = traitlets.List(traitlets.Float(), [0.0, 0.0, -110.0]).tag(sync=True)
    box_thickness = traitlets.Float(7.0).tag(sync=True)
    camera = traitlets.List(traitlets.Float(), [250.0, 60.0, 120.0]).tag(sync=True)
    # the view fills the width it is given with this aspect (width : height), at most this share of the
    # window's height tall
    width = traitlets.Int(640).tag(sync=True)
    height = traitlets.Int(480).tag(sync=True)
    max_height = traitlets.Float(0.8).tag(sync=True)

    #: how fast a filter's light fades after its joint leaves, per frame
    FADE = 0.85

    def __init__(self, engine, instrument=None, ghost: bool = True, chunk_frames: int = 4, **kwargs):
        skeleton = engine.motion.skeleton
        parents = skeleton.parents
        bones = [i for child, parent in enumerate(parents) if parent >= 0 for i in (child, parent)]
        filters = (instrument.bank if instrument is not None else ModalBank()).positions()
        kwargs.setdefault("layout", widgets.Layout(flex="3 1 420px", min_width="240px"))  # grows; never pushes the panels off
        super().__init__(bones=bones, n_points=len(parents), filters=filters.reshape(-1).tolist(), **kwargs)
        self.engine, self.instrument, self.ghost, self.chunk_frames = engine, instrument, ghost, chunk_frames
        self._pending: list[bytes] = []
        self._levels = np.zeros(len(filters))
        self._recording = (None, None)  # (motion, its positions)
        self.floor_y = float(self._recording_positions()[..., 1].min()) - 2.0
        engine.add_listener(self.on_frame)

    def _recording_positions(self) -> np.ndarray:
        motion = self.engine.motion
        if self._recording[0] is not motion:
            self._recording = (motion, motion.positions())
        return self._recording[1]

    def _box(self, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Centre, world rotation and length of the box along the oriented joint's bone (NaN: none)."""
        o = self.engine.controls.orientation
        if o is None:
            return NO_BOX
        skeleton = self.engine.motion.skeleton
        children = [c for c, p in enumerate(skeleton.parents) if p == o.joint]
        if not children:
            return NO_BOX
        child = children[0]
        world, j = rotations[o.joint], skeleton.parents[o.joint]
        while j >= 0:
            world, j = quat_mul(rotations[j], world), skeleton.parents[j]
        bone = skeleton.offsets[child]
        q = quat_mul(world, _turn_x_onto(bone))
        centre = (positions[o.joint] + positions[child]) / 2
        return np.concatenate([centre, q, [np.linalg.norm(bone)]]).astype(np.float32)

    def pack(self, index: int, rotations: np.ndarray, positions: np.ndarray) -> bytes:
        """One frame as the browser reads it (layout in ``js/view.js``)."""
        ghost = self._recording_positions()[min(self.engine.playhead_frame, self.engine.motion.n_frames - 1)] if self.ghost else None
        targets = np.array([r.target for r in self.engine.controls.reaches], dtype=np.float32).reshape(-1)
        if self.instrument is not None:
            strengths = self.instrument.exciter.strengths(positions[self.instrument.points])
            self._levels = np.maximum(self._levels * self.FADE, strengths)
        header = [index, len(positions), ghost is not None, len(targets) // 3, len(self._levels)]
        parts = [np.asarray(header, np.float32), positions.reshape(-1)]
        if ghost is not None:
            parts.append(ghost.reshape(-1))
        parts += [self._box(rotations, positions), targets, self._levels]
        return np.concatenate([np.asarray(p, np.float32) for p in parts]).tobytes()

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: pack the frame; send every ``chunk_frames`` to all open views of this widget."""
        self._pending.append(self.pack(index, rotations, positions))
        if len(self._pending) >= self.chunk_frames:
            self.frames, self._pending = b"".join(self._pending), []

    def close(self):
        self.engine.remove_listener(self.on_frame)
        super().close()
