"""enc and int (DESIGN.md §4): autoencoding passes per step, and how many of them re-set the held joint."""

from __future__ import annotations

import ipywidgets as widgets

from .common import Status

__all__ = ["IterationControls"]


class IterationControls(widgets.VBox):
    """Two sliders; int can never pass enc (its maximum follows enc)."""

    def __init__(self, engine, most: int = 20, **kwargs):
        self.engine = engine
        c = engine.controls
        self.enc = widgets.IntSlider(value=c.enc, min=1, max=max(most, c.enc), description="enc", tooltip="autoencoding passes per step")
        self.int = widgets.IntSlider(value=c.int, min=0, max=c.enc, description="int",
                                     tooltip="passes before which the held joint is set again (≤ enc)")
        self.status = Status()
        self._showing = False
        super().__init__([self.enc, self.int, self.status], **kwargs)
        self.enc.observe(self._apply, "value")
        self.int.observe(self._apply, "value")
        engine.watch(self._show)

    def _apply(self, change=None) -> None:
        if self._showing:
            return
        self._showing = True
        try:
            self.int.max = self.enc.value  # lowers int with it when needed
            self.status.run(self.engine.set_iterations, self.enc.value, self.int.value)
        finally:
            self._showing = False

    def _show(self, controls) -> None:
        """Engine watcher: show values set elsewhere."""
        if self._showing:
            return
        self._showing = True
        try:
            self.int.max = max(controls.enc, self.int.max)
            self.enc.value = controls.enc
            self.int.value = controls.int
            self.int.max = controls.enc
        finally:
            self._showing = False
