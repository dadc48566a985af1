"""The recording and the playhead (docs/design.md §3): clip, frame range, increment, play/pause, loop."""

from __future__ import annotations

import ipywidgets as widgets

from ..core.motion import load_motion
from ..core.motion.deepmimic import bundled_clips
from .common import Echo, KernelThread, Status

__all__ = ["PlayheadControls"]


def default_clips(motion) -> list[str]:
    """The motion itself, and when it is a bundled humanoid clip, the other humanoid clips too."""
    clips = [motion.source]
    if motion.source.startswith("deepmimic:"):
        clips += [f"deepmimic:{name}" for name in bundled_clips() if not name.startswith("walker/")]
    return list(dict.fromkeys(clips))


class PlayheadControls(widgets.VBox):
    """Which recording the model reads, where, how fast; and the engine clock's play/pause.

    Increment 0 holds the playhead on one window: the dancer keeps breathing through the model but
    stays in place, which is how to study a control on its own.
    """

    def __init__(self, engine, clips: list[str] | None = None, **kwargs):
        self.engine = engine
        p = engine.controls.playhead
        wide = {"description_width": "110px"}
        self.clip = widgets.Dropdown(
            options=clips or default_clips(engine.motion),
            value=engine.motion.source,
            description="recording",
            style=wide,
            tooltip="The motion capture the model reads from: another clip changes the dance.",
        )
        self.range = widgets.IntRangeSlider(
            value=(p.start, p.stop),
            min=0,
            max=engine.motion.n_frames,
            description="part (frames)",
            style=wide,
            tooltip="Which frames of the recording the playhead moves through (50 frames a second).",
        )
        self.increment = widgets.IntSlider(
            value=p.increment,
            min=-8,
            max=8,
            description="speed (frames/step)",
            style=wide,
            tooltip="Frames the playhead moves each step: 4 plays at the recording's speed, 0 holds one moment, negative plays backwards.",
        )
        self.loop = widgets.Checkbox(value=p.loop, description="loop", indent=False, tooltip="Start the part again when it ends.")
        self.play = widgets.ToggleButton(
            value=engine.running, description="play", icon="play", tooltip="Pause or play the dancer (motion, view and sound)."
        )
        self.status = Status()
        self.echo = Echo()
        super().__init__([self.clip, self.range, self.increment, widgets.HBox([self.play, self.loop]), self.status], **kwargs)
        self.clip.observe(self._on_clip, "value")
        for w in (self.range, self.increment, self.loop):
            w.observe(self._apply, "value")
        self.play.observe(self._on_play, "value")
        kernel = KernelThread()
        engine.watch(lambda controls: kernel.call_latest(self._show, self._show, controls))
        self._label_play()

    def _on_clip(self, change) -> None:
        # a file that cannot be read or does not fit the model: say so, keep dancing the current one
        self.status.run(lambda: self.engine.set_motion(load_motion(change["new"])))

    def _apply(self, change=None) -> None:
        if self.echo:
            return
        start, stop = self.range.value
        self.status.run(self.engine.set_playhead, start, stop, self.increment.value, self.loop.value)

    def _on_play(self, change) -> None:
        self.engine.start() if change["new"] else self.engine.stop()
        self._label_play()

    def _label_play(self) -> None:
        self.play.description, self.play.icon = ("pause", "pause") if self.play.value else ("play", "play")

    def _show(self, controls) -> None:
        """Engine watcher: show the playhead, also after a clip change or a change made elsewhere."""
        p = controls.playhead
        with self.echo:
            self.range.max = self.engine.motion.n_frames
            self.range.value = (p.start, p.stop)
            self.increment.value, self.loop.value = p.increment, p.loop
