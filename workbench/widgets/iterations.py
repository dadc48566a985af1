"""enc and int (docs/design.md §4): passes through the model per step, and in how many the held joint is set."""

from __future__ import annotations

import ipywidgets as widgets

from .common import Echo, KernelThread, Status

__all__ = ["IterationControls"]


class IterationControls(widgets.VBox):
    """Two sliders; int can never pass enc (its maximum follows enc). Lowering enc cuts int to it, and
    raising enc again gives back the int chosen before (or set elsewhere: code, OSC, a session)."""

    def __init__(self, engine, most: int = 20, **kwargs):
        self.engine = engine
        c = engine.controls
        wide = {"description_width": "45%"}
        self.enc = widgets.IntSlider(
            value=c.enc,
            min=1,
            max=max(most, c.enc),
            description="passes through the model (enc)",
            style=wide,
            tooltip="How many times each step's window goes through the model: more passes, more of the body follows the held joint.",
        )
        self.int = widgets.IntSlider(
            value=c.int,
            min=0,
            max=c.enc,
            description="passes with the joint held (int)",
            style=wide,
            tooltip="In how many of those passes your orientation is set again (0 … enc): at int = enc it shows fully.",
        )
        self.status = Status()
        self.echo = Echo()
        self._wanted = c.int  # the int chosen: what raising enc gives back
        self._applied = (c.enc, c.int)  # what this panel last set: the engine's answer to it is no new choice
        super().__init__([self.enc, self.int, self.status], **kwargs)
        self.enc.observe(self._apply, "value")
        self.int.observe(self._apply, "value")
        kernel = KernelThread()
        engine.watch(lambda controls: kernel.call_latest(self._show, self._show, controls))

    def _apply(self, change=None) -> None:
        if self.echo:
            return
        with self.echo:
            if change is not None and change["owner"] is self.int:
                self._wanted = self.int.value
            self._set_int(min(self._wanted, self.enc.value), self.enc.value)
            self._applied = (self.enc.value, self.int.value)
            self.status.run(self.engine.set_iterations, self.enc.value, self.int.value)

    def _set_int(self, value: int, most: int) -> None:
        self.int.max = max(most, self.int.value)  # never below the value shown: the slider would clamp it
        self.int.value = value
        self.int.max = most

    def _show(self, controls) -> None:
        """Engine watcher: show values set elsewhere."""
        if self.echo:
            return
        if (controls.enc, controls.int) != self._applied:
            self._wanted, self._applied = controls.int, (controls.enc, controls.int)
        with self.echo:
            self.int.max = max(controls.enc, self.int.max)
            self.enc.value = controls.enc
            self.int.value = controls.int
            self.int.max = controls.enc
