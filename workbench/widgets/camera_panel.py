"""The camera in the workbench: the person in front of it steers a joint of the dancer (docs/design.md §7b).

The page tracks the person (`CameraTracker`, ``js/webcam.js``: the browser's camera, MoveNet on
TensorFlow.js's WebAssembly backend, ``js/tracker.js``) and sends only the keypoints; the panel hands them
to a `CameraPuppeteer`, made anew whenever a setting changes. The tracker's code, model and .wasm files
come from the kernel the first time the camera starts, so that the page fetches nothing from anywhere.
"""

from __future__ import annotations

import math
import time

import anywidget
import ipywidgets as widgets
import traitlets

from ..core.engine.camera import KEYPOINTS, QUICK, ROLES, STEADY_HZ, CameraPuppeteer, OneEuro
from ..core.errors import ControlError
from .common import STATIC, KernelThread, Line, Status, bundle
from .joint_selector import joint_options

__all__ = ["CameraPanel", "CameraTracker"]

#: what the kernel sends the page for the tracker, in the order js/webcam.js reads them
TRACKER_FILES = (
    "tracker.js",
    "tracker/movenet-lightning.json",
    "tracker/movenet-lightning.bin",
    "tracker/tfjs-backend-wasm.wasm",
    "tracker/tfjs-backend-wasm-simd.wasm",
    "tracker/tfjs-backend-wasm-threaded-simd.wasm",
)
SAME_LIMB = "the same limb (mirrored: the other side)"
PRIVACY = "The picture stays in your browser: only where your joints are (17 points a frame) goes to the dancer."
WIDE = {"description_width": "110px"}


class CameraTracker(anywidget.AnyWidget):
    """The page's camera and pose tracker: Start/Stop, a small preview with the tracked keypoints; every
    tracked frame comes to ``on_landmarks(points (17, 3), t)`` on the kernel's thread."""

    what = "the camera"

    _esm = bundle("webcam.js")
    running = traitlets.Bool(False).tag(sync=True)  # the page is tracking now
    mirror = traitlets.Bool(True).tag(sync=True)  # the preview as a mirror shows it
    min_score = traitlets.Float(0.3).tag(sync=True)  # keypoints drawn from this confidence up
    steering = traitlets.Int(KEYPOINTS.index("right_wrist")).tag(sync=True)  # the keypoint drawn red

    def __init__(self, on_landmarks=None, **kwargs):
        super().__init__(**kwargs)
        self.on_landmarks = on_landmarks
        self.received = 0
        self.on_msg(self._on_msg)

    def _on_msg(self, _, content, buffers) -> None:
        kind = content.get("type") if isinstance(content, dict) else None
        if kind == "tracker":
            self.send({"type": "tracker"}, [(STATIC / name).read_bytes() for name in TRACKER_FILES])
        elif kind == "landmarks" and self.on_landmarks is not None:
            self.received += 1
            self.on_landmarks(content["points"], content["t"])


def smoothing_sliders() -> tuple[widgets.FloatSlider, widgets.FloatSlider]:
    """The One Euro filter's two settings in plain words: how steady when you hold still, how quick when you move."""
    steady = widgets.FloatSlider(
        value=STEADY_HZ,
        min=0.2,
        max=5.0,
        step=0.1,
        description="steadiness",
        style=WIDE,
        readout_format=".1f",
        tooltip="Low: the dancer follows only slow movements, steadily; high: it follows every tremor at once "
        "(the One Euro filter's cutoff in Hz, when you hold still).",
    )
    quick = widgets.FloatSlider(
        value=QUICK,
        min=0.0,
        max=0.2,
        step=0.005,
        description="quick moves",
        style=WIDE,
        readout_format=".3f",
        tooltip="How much sooner a fast movement comes through: 0, as steady moving as still (quick moves "
        "lag); high, quick moves come at once and only stillness is smoothed (the One Euro filter's "
        "cutoff rise in Hz per cm/s of movement).",
    )
    return steady, quick


class CameraPanel(widgets.VBox):
    """Start the camera; which of your joints steers which of the dancer's, how (a target, or the bone's
    direction), mirrored or not, how steady when still and how quick when moving; "set neutral"; what the
    camera does now, refreshed four times a second."""

    def __init__(self, engine, tracker: CameraTracker | None = None, **kwargs):
        self.engine, self.kernel = engine, KernelThread()
        self.puppeteer: CameraPuppeteer | None = None
        self.taps: list = []  # also called with every frame and its time (the kernel's clock): `RecordPanel.on_landmarks`
        self._clock = math.inf  # the kernel's clock less the page's, at its least: how a frame's time is read here
        # the workbench hands its tracker from dancer to dancer (`Workbench._loaded`)
        self.tracker = tracker or CameraTracker()
        self.tracker.on_landmarks = self._on_landmarks
        steering = [(f"{side} {part}", f"{side}_{part}") for side in ("right", "left") for part in ROLES]
        self.joint = widgets.Dropdown(
            options=steering, value="right_wrist", description="your joint", style=WIDE, tooltip="Which of your joints steers."
        )
        self.dancer = widgets.Dropdown(
            options=[(SAME_LIMB, ""), *joint_options(engine.motion.skeleton)],
            value="",
            description="the dancer's",
            style=WIDE,
            tooltip="Which of the dancer's joints yours steers (for a direction, one that turns: not an end site).",
        )
        self.mode = widgets.ToggleButtons(
            options=[("a target", "position"), ("its direction", "orientation")],
            value="position",
            description="it steers",
            style=WIDE,
            tooltip="What your joint gives the dancer: a place to reach for, or a direction to hold.",
            tooltips=[
                "Where your joint is, from your shoulder (or hip), is where the dancer's reaches.",
                "The way the bone ending at your joint points is the way the dancer's points (the joint held).",
            ],
        )
        self.mirror = widgets.Checkbox(
            value=True,
            description="mirror: the dancer as your mirror image",
            indent=False,
            tooltip="Ticked, your right hand moves the dancer's left; not, the dancer moves as you do.",
        )
        self.steady, self.quick = smoothing_sliders()
        self.neutral = widgets.Button(description="set neutral", tooltip="Your pose now is the dancer's usual pose.")
        self.state = Status("camera off", description="status", style=WIDE, tooltip="What the camera does now.")
        self.status = Status()
        super().__init__(
            [
                Line(PRIVACY),
                self.tracker,
                self.joint,
                self.dancer,
                self.mode,
                self.mirror,
                self.steady,
                self.quick,
                self.neutral,
                self.state,
                self.status,
            ],
            **kwargs,
        )
        for control in (self.joint, self.dancer, self.mode, self.mirror):
            control.observe(self._rebuild, "value")
        for control in (self.steady, self.quick):
            control.observe(self._resmooth, "value")
        self.tracker.observe(self._on_running, "running")
        self.neutral.on_click(lambda _: self.status.run(self._set_neutral))
        self._repeat = self.kernel.every(0.25, self.refresh)
        self._rebuild()

    def _rebuild(self, change=None) -> None:
        """A new puppeteer for the settings now (the joint it steered let go)."""
        if self.puppeteer is not None:
            self.puppeteer.stop()
        self.tracker.mirror = self.mirror.value
        self.tracker.steering = KEYPOINTS.index(self.joint.value)
        self.status.run(self._make)

    def _make(self) -> None:
        self.puppeteer = None
        self.puppeteer = CameraPuppeteer(
            self.engine,
            self.joint.value,
            self.dancer.value or None,
            mode=self.mode.value,
            mirror=self.mirror.value,
            steady_hz=self.steady.value,
            quick=self.quick.value,
        )

    def _resmooth(self, change=None) -> None:
        """The smoothing's settings change only the smoothing (a whole new filter): the joint stays held."""
        if self.puppeteer is not None:
            self.puppeteer.smoothing = OneEuro(self.steady.value, self.quick.value)

    def _set_neutral(self) -> None:
        if self.puppeteer is None:
            raise ControlError("set neutral: the camera's settings were refused, so nothing steers")
        self.puppeteer.set_neutral()

    def _on_landmarks(self, points, t) -> None:
        """A frame from the page, its time on the kernel's clock (the page's, shifted by the least delay
        seen), which `refresh` reads too; then to each of ``taps`` (a take being recorded)."""
        self._clock = min(self._clock, time.monotonic() - t)
        if self.puppeteer is not None:
            self.status.run(self.puppeteer.on_landmarks, points, t + self._clock)
        for tap in self.taps:
            self.status.run(tap, points, t + self._clock)

    def _on_running(self, change) -> None:
        if not change["new"] and self.puppeteer is not None:
            self.puppeteer.stop()  # the page stopped the camera: the joint goes

    def refresh(self) -> None:
        """Let go of a joint not seen for a moment (no frames either), and say what the camera does."""
        camera = self.puppeteer
        if camera is None:
            return
        camera.check()
        if not self.tracker.running:
            self.state.value = "camera off: press start (your browser asks once whether the page may use it)"
        else:
            steers = f" → the dancer's {camera.dancer_joint.replace('_', ' ')}" if camera.holding else ""
            self.state.value = f"{camera.status}{steers} · {camera.frames} frames"

    def close(self):
        if self.comm is not None:  # not yet closed (a widget is closed again when it is collected)
            self._repeat.cancel()
            self.tracker.unobserve(self._on_running, "running")  # a tracker handed on serves the next panel only
            if self.tracker.on_landmarks == self._on_landmarks:
                self.tracker.on_landmarks = None
            if self.puppeteer is not None:
                self.puppeteer.stop()
        super().close()
