"""Joint position control (DESIGN.md §5): which joint, the target (pad + z slider), png and sca."""

from __future__ import annotations

import ipywidgets as widgets

from .common import Status
from .joint_selector import JointSelector
from .target_pad import TargetPad

__all__ = ["ReachControls"]


class ReachControls(widgets.VBox):
    """Pull one joint toward a target; the pad shows where that joint goes in the recording.

    Several joints can reach at once through the engine (``engine.set_reach``); this panel edits one of
    them, the one its selector shows, and leaves the others as they are.
    """

    def __init__(self, engine, joint: str = "right_hand", png: int = 20, sca: float = 1.0, **kwargs):
        self.engine = engine
        skeleton = engine.motion.skeleton
        self.active = widgets.Checkbox(value=False, description="reach for a target", indent=False)
        self.joint = JointSelector(skeleton, joint)
        self.pad = TargetPad()
        self.z = widgets.FloatSlider(value=0.0, min=-120, max=120, step=1, description="z cm", tooltip="+z: the dancer's right")
        self.png = widgets.IntSlider(value=png, min=1, max=50, description="png", tooltip="neighbours averaged around each position")
        self.sca = widgets.FloatSlider(value=sca, min=-1.0, max=1.0, step=0.05, description="sca",
                                       tooltip="scale of the latent difference; negative moves away")
        self.status = Status()
        self._showing = False
        super().__init__([widgets.HBox([self.active, self.joint]), widgets.HTML("target: x forward, y up (pad), z (slider), cm from the root"),
                          self.pad, self.z, self.png, self.sca, self.status], **kwargs)
        self._show_recording()
        self.joint.observe(self._on_joint, "value")
        for w in (self.active, self.z, self.png, self.sca):
            w.observe(self._apply, "value")
        self.pad.observe(self._apply, ["x", "y"])
        engine.watch(self._show)

    @property
    def target(self) -> tuple[float, float, float]:
        return (self.pad.x, self.pad.y, self.z.value)

    def _show_recording(self) -> None:
        """The joint's path through the recording on the pad; png up to the recording's windows."""
        motion = self.engine.motion
        point = motion.skeleton.index(self.joint.value)
        self.pad.show_reach(motion.positions()[:, point])
        self.png.max = max(1, min(50, motion.n_frames - self.engine.seq_len + 1))

    def _on_joint(self, change) -> None:
        """Let the previous joint go and take hold of the new one."""
        self._showing = True
        try:
            self.engine.clear_reach(change["old"])
            self._show_recording()
        finally:
            self._showing = False
        self._apply()

    def _apply(self, change=None) -> None:
        if self._showing:
            return
        self._showing = True
        try:
            self.pad.active = self.active.value
            if self.active.value:
                self.status.run(self.engine.set_reach, self.joint.value, self.target, png=self.png.value, sca=self.sca.value)
            else:
                self.engine.clear_reach(self.joint.value)
        finally:
            self._showing = False

    def _show(self, controls) -> None:
        """Engine watcher: show this joint's reach when it was set elsewhere (OSC, the sensor, code)."""
        if self._showing:
            return
        point = self.engine.motion.skeleton.index(self.joint.value)
        mine = [r for r in controls.reaches if r.point == point]
        self._showing = True
        try:
            self.active.value = self.pad.active = bool(mine)
            if mine:
                r = mine[0]
                self.pad.x, self.pad.y = float(r.target[0]), float(r.target[1])
                self.z.value, self.png.value, self.sca.value = float(r.target[2]), r.png, r.sca
        finally:
            self._showing = False
