"""The x/y pad of position control: drag to place a target, cm relative to the root (x forward, y up)."""

from __future__ import annotations

import anywidget
import numpy as np
import traitlets

from .common import bundle

__all__ = ["TargetPad"]


class TargetPad(anywidget.AnyWidget):
    """A square pad; ``cloud`` shows where the joint goes in the recording, i.e. what it can reach."""

    _esm = bundle("pad.js")
    x = traitlets.Float(0.0).tag(sync=True)
    y = traitlets.Float(0.0).tag(sync=True)
    span = traitlets.Float(120.0).tag(sync=True)  # cm from the centre to each edge
    size = traitlets.Int(220).tag(sync=True)  # pixels
    active = traitlets.Bool(False).tag(sync=True)
    cloud = traitlets.List(traitlets.Float()).tag(sync=True)  # flat x, y pairs

    def show_reach(self, positions: np.ndarray, most: int = 600) -> None:
        """Show ``positions (n, 3)`` (a joint through the recording) as the reachable cloud."""
        step = max(1, len(positions) // most)
        self.cloud = np.asarray(positions)[::step, :2].reshape(-1).round(1).tolist()
