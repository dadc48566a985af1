"""The 3D dancer view: the body, the recording as a ghost, the controls, the instrument's filters — and
hands-on control: the page's drags and clicks set the engine's controls.

An engine listener packs every frame (50 fps, on the engine's clock) and sends them ``chunk_frames`` at
a time as one binary message (see ``js/view.js`` for the layout; one a message, so that a frame waits for
no later one: four a message made the dancer answer a camera 60 ms later, docs/results.md); the browser
plays them out on its own 50 fps clock a little behind their arrival, because messages reach it in bursts. Drawn in
the browser with three.js, bundled at build time, so the view needs nothing from outside hosts.
What a person does in the view comes back as a message on the kernel's thread (`move_target`, `turn`,
`select`); the panels show the result through their engine watchers, as they show OSC's or MIDI's.
"""

from __future__ import annotations

import anywidget
import ipywidgets as widgets
import numpy as np
import traitlets

from ..core.errors import WorkbenchError
from ..core.instrument import ModalBank
from ..core.motion.roles import body_height
from ..core.quat import quat_between, quat_conj, quat_mul, quat_rotate
from .common import bundle

__all__ = ["DancerView"]

NO_BOX = np.full(8, np.nan, dtype=np.float32)
#: the most recorded positions the reach's region shows (a long recording's are thinned evenly)
REGION_POINTS = 600

#: a body part's radius as a share of the dancer's height, by role (side left out); others take their parent's
RADIUS = {
    "root": 0.062,
    "pelvis": 0.062,
    "spine": 0.062,
    "chest": 0.064,
    "neck": 0.028,
    "head": 0.068,
    "clavicle": 0.034,
    "shoulder": 0.032,
    "elbow": 0.026,
    "hand": 0.022,
    "hip": 0.046,
    "knee": 0.034,
    "foot": 0.026,
    "toes": 0.02,
}


def _world(rotations: np.ndarray, parents, joint: int) -> np.ndarray:
    """The world rotation of ``joint`` (the identity for −1): its local rotation and its ancestors'."""
    world = np.array([1.0, 0.0, 0.0, 0.0])
    while joint >= 0:
        world, joint = quat_mul(rotations[joint], world), parents[joint]
    return world


def body_shape(skeleton, height: float) -> tuple[list[float], list[float]]:
    """Each point's radius in cm (by its role; a point without one takes its parent's, the head's own
    points none) and where the head's sphere goes: [head point, a, b, t], its centre a + t·(b − a)."""
    role = {own: common.removeprefix("left_").removeprefix("right_") for common, own in reversed(skeleton.aliases.items())}
    head = skeleton.names.index(skeleton.aliases["head"]) if "head" in skeleton.aliases else None
    radii = []
    for i, (name, parent) in enumerate(zip(skeleton.names, skeleton.parents)):
        if parent >= 0 and (parent == head or radii[parent] == 0.0):
            radii.append(0.0)  # inside the head
        elif role.get(name) in RADIUS:
            radii.append(RADIUS[role[name]] * height)
        else:
            radii.append(radii[parent] if parent >= 0 else RADIUS["root"] * height)
    if head is None:
        return radii, []
    children = [c for c, p in enumerate(skeleton.parents) if p == head]
    if children:  # a head joint with the top of the head above it
        return radii, [head, head, children[0], 0.5]
    parent, length = skeleton.parents[head], float(np.linalg.norm(skeleton.offsets[head]))
    return radii, [head, parent, head, float(np.clip(1 - 0.6 * radii[head] / max(length, 1e-6), 0.3, 1.0))]


class DancerView(anywidget.AnyWidget):
    """The dancer drawn live from an `Engine` (and, optionally, the filters of an `Instrument`).

    The body has volume and a contact shadow; the recording's ghost is translucent beside it. The
    orientation-controlled joint's bone is an elongated red box with a ring at its end, each
    position-control target a red ball, and every filter a small quiet dot that lights up with the
    strength of a strike and fades as the filter rings down, while the joint that struck it glows.
    Drag a red ball and the target follows; drag the ring and the held joint turns; click a joint to
    take hold of it. It takes the width it is given and keeps the aspect of ``width`` : ``height``;
    ``simple`` draws the plain stick figure instead (for a slow machine).
    """

    what = "the 3D view"

    _esm = bundle("view.js")
    frames = traitlets.Bytes(b"").tag(sync=True)
    # the page's jitter buffer: the frame of the last second that came latest waits between half this and this
    # (a frame a message: 40 rather than 60, then 20 rather than 40, each took 15-20 ms off the camera's way and
    # skipped no more frames; at 20 a frame in 250 or fewer comes after its turn, docs/results.md)
    delay_ms = traitlets.Float(20.0).tag(sync=True)
    bones = traitlets.List(traitlets.Int()).tag(sync=True)
    n_points = traitlets.Int(0).tag(sync=True)
    radii = traitlets.List(traitlets.Float()).tag(sync=True)  # cm, per point
    head = traitlets.List(traitlets.Float()).tag(sync=True)  # [head point, a, b, t]: the head's centre a + t·(b − a)
    labels = traitlets.List(traitlets.Unicode()).tag(sync=True)  # each point in plain words, for the hints
    holds = traitlets.List(traitlets.Int()).tag(sync=True)  # the joint a click on each point holds
    filters = traitlets.List(traitlets.Float()).tag(sync=True)
    bounds = traitlets.List(traitlets.Float()).tag(sync=True)  # what the camera keeps in view: min xyz, max xyz
    floor_y = traitlets.Float(-90.0).tag(sync=True)
    ghost_offset = traitlets.List(traitlets.Float(), [0.0, 0.0, -110.0]).tag(sync=True)
    box_thickness = traitlets.Float(7.0).tag(sync=True)  # cm at least: the box encloses the held limb
    camera = traitlets.List(traitlets.Float(), [250.0, 60.0, 120.0]).tag(
        sync=True
    )  # where the camera starts, seen from the centre
    simple = traitlets.Bool(False).tag(sync=True)  # the plain stick figure: lines and dots, no lights
    trail = traitlets.Bool(True).tag(sync=True)  # the controlled joint's path over the last second
    # where the reaching joint was recorded (float32: its point, then N×3 positions, cm; at most `REGION_POINTS`),
    # shown as a faint cloud while ``show_region``: a target within it the joint gets to
    region = traitlets.Bytes(b"").tag(sync=True)
    show_region = traitlets.Bool(True).tag(sync=True)
    # the view fills the width it is given with this aspect (width : height), at most this share of the
    # window's height tall
    width = traitlets.Int(640).tag(sync=True)
    height = traitlets.Int(480).tag(sync=True)
    max_height = traitlets.Float(0.8).tag(sync=True)

    # how many dancers this view has shown: the page draws a new one (`follow`) in the views it shows,
    # without loading the view's code again (see `Workbench._loaded`)
    dancer = traitlets.Int(0).tag(sync=True)

    def __init__(self, engine, instrument=None, ghost: bool = True, chunk_frames: int = 1, **kwargs):
        kwargs.setdefault("layout", widgets.Layout(flex="3 1 420px", min_width="240px"))  # grows; never pushes the panels off
        self.ghost, self.chunk_frames = ghost, chunk_frames
        offset = kwargs.get("ghost_offset", self.ghost_offset)  # its default, before the widget is made
        super().__init__(**self._bind(engine, instrument, offset), **kwargs)
        self.add_class("workbench-view-host")
        self.on_msg(self._on_msg)
        engine.add_listener(self.on_frame)

    def follow(self, engine, instrument=None) -> None:
        """Draw ``engine``'s dancer from now on (a skeleton of another size or shape too), in place of the
        one shown: the page draws the new figure in the same view."""
        self.engine.remove_listener(self.on_frame)
        with self.hold_sync():
            for name, value in self._bind(engine, instrument, self.ghost_offset).items():
                setattr(self, name, value)
            self.frames, self.region = b"", b""  # the old dancer's, which the new figure cannot read
            self.dancer += 1
        engine.add_listener(self.on_frame)

    def _bind(self, engine, instrument, ghost_offset) -> dict:
        """Take ``engine`` (and ``instrument``, whose filters light up) as this view's; returns the traits
        that describe its dancer to the page."""
        skeleton = engine.motion.skeleton
        parents = skeleton.parents
        bones = [i for child, parent in enumerate(parents) if parent >= 0 for i in (child, parent)]
        filters = (instrument.bank if instrument is not None else ModalBank()).positions()
        recording = engine.motion.positions()
        height = body_height(skeleton) or float(np.median(np.ptp(recording[..., 1], axis=1)))
        radii, head = body_shape(skeleton, height)
        self._children = [[c for c, p in enumerate(parents) if p == j] for j in range(len(parents))]
        common = {own: name for name, own in reversed(skeleton.aliases.items())}
        self._names = [common.get(own, own) for own in skeleton.names]  # what the engine and the panels call them
        holds = [i if i < skeleton.n_joints and self._children[i] else max(parents[i], 0) for i in range(len(parents))]
        self.engine, self.instrument = engine, instrument
        self._pending: list[bytes] = []
        self._levels = np.zeros(len(filters))
        self._fade = np.zeros(len(filters))  # the light each filter was struck with: it loses that much over one T60
        self._near = np.zeros(len(filters), dtype=bool)
        self._latest = None  # (rotations, positions) of the newest frame, for turns and clicks
        self._region_of = None  # (point, recording) whose positions `region` holds
        self._recording = (engine.motion, recording)
        floor_y = float(recording[..., 1].min()) - 2.0
        seen = [recording.reshape(-1, 3), filters] + ([recording.reshape(-1, 3) + np.asarray(ghost_offset)] if self.ghost else [])
        low, high = np.min([s.min(0) for s in seen], axis=0), np.max([s.max(0) for s in seen], axis=0)
        return {
            "bones": bones,
            "n_points": len(parents),
            "filters": filters.reshape(-1).tolist(),
            "radii": radii,
            "head": head,
            "labels": [n.replace("_", " ") for n in self._names],
            "holds": holds,
            "floor_y": floor_y,
            "bounds": [float(low[0]), floor_y, float(low[2]), *map(float, high)],
        }

    def _recording_positions(self) -> np.ndarray:
        motion = self.engine.motion
        if self._recording[0] is not motion:
            self._recording = (motion, motion.positions())
        return self._recording[1]

    def _box(self, o, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Centre, world rotation and length of the box along the oriented joint's bone (NaN: none)."""
        if o is None or not self._children[o.joint]:
            return NO_BOX
        skeleton = self.engine.motion.skeleton
        child = self._children[o.joint][0]
        bone = skeleton.offsets[child]
        q = quat_mul(_world(rotations, skeleton.parents, o.joint), quat_between(np.array([1.0, 0.0, 0.0]), bone))
        centre = (positions[o.joint] + positions[child]) / 2
        return np.concatenate([centre, q, [np.linalg.norm(bone)]]).astype(np.float32)

    def _light(self, positions: np.ndarray) -> np.ndarray:
        """Each filter's light: a strike (the exciter's rule: a joint has just come near) sets it to the
        strike's strength, and it fades to dark over the filter's T60, as its ring dies away by 60 dB.
        Returns (filter, point) for each filter struck now and the exciting point nearest it. (The
        exciter's own events come only while a page plays the sound; the view lights up either way.)"""
        if self.instrument is None:
            return np.zeros((0, 2))
        exciter, config = self.instrument.exciter, self.instrument.bank.config
        points = np.asarray(self.instrument.points, dtype=int)
        where = positions[points]
        strengths = exciter.strengths(where) if np.isfinite(where).all() else np.zeros(len(self._levels))
        struck = np.flatnonzero((strengths > 0) & ~self._near)
        self._near = strengths > 0
        t60 = np.clip(config.t60 if config.t60s is None else np.asarray(config.t60s, float).reshape(-1), 1e-3, None)
        self._levels = np.maximum(self._levels - self._fade / (t60 * exciter.fps), 0.0)
        self._levels[struck] = np.maximum(self._levels[struck], strengths[struck])
        if exciter.config.kind == "noise":  # noise sounds for as long as a joint stays near
            self._levels = np.maximum(self._levels, strengths)
        self._fade[struck] = self._levels[struck]
        if not len(struck):
            return np.zeros((0, 2))
        nearest = np.linalg.norm(exciter.filter_positions[struck, None] - where[None], axis=-1).argmin(axis=1)
        return np.stack([struck, points[nearest]], axis=1)

    def pack(self, index: int, rotations: np.ndarray, positions: np.ndarray) -> bytes:
        """One frame as the browser reads it (layout in ``js/view.js``)."""
        self._latest = (rotations, positions)
        controls = self.engine.controls
        ghost = (
            self._recording_positions()[min(self.engine.playhead_frame, self.engine.motion.n_frames - 1)] if self.ghost else None
        )
        o, reaches = controls.orientation, controls.reaches
        targets = np.array([[r.point, *r.target] for r in reaches], dtype=np.float32).reshape(-1)
        strikes = self._light(positions)
        held = o.joint if o is not None else -1
        trail = (self._children[o.joint] or [o.joint])[0] if o is not None else reaches[-1].point if reaches else -1
        header = [index, len(positions), ghost is not None, len(reaches), len(self._levels), len(strikes), held, trail]
        parts = [np.asarray(header, np.float32), positions.reshape(-1)]
        if ghost is not None:
            parts.append(ghost.reshape(-1))
        parts += [self._box(o, rotations, positions), targets, self._levels, strikes.reshape(-1)]
        if reaches and (reaches[-1].point, self.engine.motion) != self._region_of:
            self._show_region(reaches[-1].point)
        return np.concatenate([np.asarray(p, np.float32) for p in parts]).tobytes()

    def _show_region(self, point: int) -> None:
        """Send where ``point`` was recorded: the window positions of its reach's index (the engine's own, so
        that a target among them is one the grip gets to), thinned to `REGION_POINTS`."""
        self._region_of = (point, self.engine.motion)
        positions = self.engine.index_for(self._names[point]).positions
        step = max(1, -(-len(positions) // REGION_POINTS))
        self.region = np.concatenate([[point], positions[::step].reshape(-1)]).astype(np.float32).tobytes()

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: pack the frame; send every ``chunk_frames`` to all open views of this widget."""
        self._pending.append(self.pack(index, rotations, positions))
        if len(self._pending) >= self.chunk_frames:
            self.frames, self._pending = b"".join(self._pending), []

    # ---- hands-on control: called on the kernel's thread, by the page's messages or by code ----
    def move_target(self, point: int, target) -> None:
        """The red ball of ``point``'s reach dragged to ``target`` (cm): its reach follows, png and sca kept."""
        reach = next((r for r in self.engine.controls.reaches if r.point == point), None)
        if reach is not None:  # else it was let go meanwhile
            self.engine.set_reach(reach.name, target)  # png and sca as the reach has them

    def turn(self, joint: int, direction) -> None:
        """The ring at the end of the held joint's bone dragged so that the bone points along ``direction``
        (world axes): the held local orientation turns by the shortest arc from where the bone points
        now, in the parent's present world rotation (so the twist about the bone is kept)."""
        o, latest = self.engine.controls.orientation, self._latest
        if o is None or o.joint != joint or latest is None or not self._children[joint]:
            return  # let go or moved meanwhile, or no frame yet
        direction = np.asarray(direction, dtype=float).reshape(3)
        if not np.isfinite(direction).all() or np.linalg.norm(direction) < 1e-9:
            return
        skeleton = self.engine.motion.skeleton
        parent = _world(latest[0], skeleton.parents, skeleton.parents[joint])
        world = quat_mul(parent, o.quat)
        now = quat_rotate(world, skeleton.offsets[self._children[joint][0]])
        local = quat_mul(quat_conj(parent), quat_mul(quat_between(now, direction), world))
        self.engine.set_orientation(o.name, quat=local / np.linalg.norm(local))

    def select(self, point: int) -> None:
        """A click on ``point``: it becomes the controlled joint. While a joint is held, the hold moves to
        the joint this point turns with, from its present orientation (nothing jumps); else the reaching
        joint (the latest reach) hands its target to it; with neither, it starts reaching for where it is."""
        controls, latest = self.engine.controls, self._latest
        if controls.orientation is not None:
            joint = self.holds[point]
            if joint != controls.orientation.joint and latest is not None:
                self.engine.set_orientation(self._names[joint], quat=latest[0][joint])
        elif controls.reaches:
            last = controls.reaches[-1]
            if point != last.point:
                self.engine.set_reach(self._names[point], last.target, png=last.png, sca=last.sca, method=last.method)
                self.engine.clear_reach(last.name)
        elif latest is not None:
            self.engine.set_reach(self._names[point], latest[1][point])

    def _on_msg(self, _, content, buffers) -> None:
        """A drag or click from the page; a value the engine refuses is said in the view's bar."""
        act = {
            "reach": lambda: self.move_target(int(content["point"]), content["target"]),
            "turn": lambda: self.turn(int(content["joint"]), content["direction"]),
            "select": lambda: self.select(int(content["point"])),
        }.get(content.get("kind") if isinstance(content, dict) else None)
        if act is None:
            return
        try:
            act()
        except WorkbenchError as exc:
            self.send({"kind": "note", "text": str(exc)})

    def close(self):
        self.engine.remove_listener(self.on_frame)
        super().close()
