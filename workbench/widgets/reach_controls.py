"""Joint position control (docs/design.md §5): which joint, the target (pad + z slider), how it reaches (the
grip or the paper's method), png and sca."""

from __future__ import annotations

import ipywidgets as widgets

from ..core.engine.controls import DEFAULT_PNG, MAX_SCA, REACH_METHODS
from .common import Echo, KernelThread, Line, Status
from .joint_selector import JointSelector
from .target_pad import TargetPad

__all__ = ["ReachControls"]

PAPERS = " (the paper's method)"  # after a reach that the paper's method makes, in the list of reaches


class ReachControls(widgets.VBox):
    """Pull one joint toward a target; the pad shows where that joint goes in the recording.

    Several joints can reach at once (``engine.set_reach`` from code, OSC or the sensor): the panel
    lists them all and edits the one its selector shows. When a reach is set elsewhere on another joint
    while this panel's joint is free, the panel turns to that joint, so what the dancer does is on screen.
    """

    def __init__(
        self, engine, joint="right_hand", png: int = DEFAULT_PNG["grip"], sca=1.0, pad: TargetPad | None = None, **kwargs
    ):
        self.engine = engine
        skeleton = engine.motion.skeleton
        wide = {"description_width": "45%"}
        self.active = widgets.Checkbox(
            value=False,
            description="reach for a target",
            indent=False,
            tooltip="Tick to pull the joint toward the target: the model changes the motion so that it goes there.",
        )
        self.joint = JointSelector(skeleton, joint, tooltip="Which joint reaches for the target.")
        self.pad = pad or TargetPad()  # the workbench hands its pad from dancer to dancer (`Workbench._loaded`)
        self.pad.x, self.pad.y, self.pad.active = 0.0, 0.0, False
        self.z = widgets.FloatSlider(
            value=0.0,
            min=-120,
            max=120,
            step=1,
            description="sideways z (cm)",
            style=wide,
            tooltip="The target's sideways place, cm from the hips: + the dancer's right, − its left.",
        )
        self.method = widgets.ToggleButtons(
            options=[("take hold", "grip"), ("the paper's method", "paper")],
            value="grip",
            description="how it reaches",
            style=wide,
            tooltip="How the joint gets to the target.",
            tooltips=[
                f"The workbench's reach: {REACH_METHODS['grip']}.",
                f"As the paper does it: {REACH_METHODS['paper'].split(': ', 1)[1]}; it often stops short.",
            ],
        )
        self.png = widgets.IntSlider(
            value=png,
            min=1,
            max=50,
            description="neighbours averaged (png)",
            style=wide,
            tooltip="How many recorded moments near the target are averaged: with the grip, one is a pose the dancer was in, more an average of poses; the paper's method takes 20.",
        )
        self.sca = widgets.FloatSlider(
            value=sca,
            min=-MAX_SCA,
            max=MAX_SCA,
            step=0.05,
            description="strength (sca)",
            style=wide,
            tooltip="How strongly the joint is pulled: 1 toward the target, 0 not at all, negative away from it; beyond ±1 the motion may stop looking real.",
        )
        self.reaching = Line("", tooltip="Every joint reaching now, whoever set it (this panel, code, OSC, the sensor).")
        self.status = Status()
        self.echo = Echo()
        super().__init__(
            [
                widgets.HBox([self.active, self.joint], layout=widgets.Layout(flex_flow="row wrap")),
                Line("target in cm from the hips: drag in the pad (x forward, y up); z below"),
                self.pad,
                self.z,
                self.method,
                self.png,
                self.sca,
                self.reaching,
                self.status,
            ],
            **kwargs,
        )
        self._show_recording()
        self.joint.observe(self._on_joint, "value")
        for w in (self.active, self.z, self.method, self.png, self.sca):
            w.observe(self._apply, "value")
        self.pad.observe(self._apply, ["x", "y"])
        kernel = KernelThread()
        engine.watch(lambda controls: kernel.call_latest(self._show, self._show, controls))

    def close(self):
        if self.comm is not None:  # not yet closed (a widget is closed again when it is collected)
            self.pad.unobserve(self._apply, ["x", "y"])  # a pad handed on serves the next panel only
        super().close()

    @property
    def target(self) -> tuple[float, float, float]:
        return (self.pad.x, self.pad.y, self.z.value)

    def _show_recording(self) -> None:
        """The joint's path through the recording on the pad; png up to the recording's windows."""
        motion = self.engine.motion
        point = motion.skeleton.index(self.joint.value)
        self.pad.show_reach(motion.positions()[:, point])
        self.png.max = max(1, motion.n_frames - self.engine.seq_len + 1)  # up to every window of the recording

    def _on_joint(self, change) -> None:
        """Let the previous joint go and take hold of the new one (when the panel is reaching)."""
        if self.echo:  # the panel turned to a joint set elsewhere: nothing to let go
            self._show_recording()
            return
        with self.echo:
            if self.active.value:
                self.engine.clear_reach(change["old"])
            self._show_recording()
        self._apply()

    def _apply(self, change=None) -> None:
        if self.echo.hears(change):
            return
        with self.echo:
            self.pad.active = self.active.value
            if self.active.value:
                if not self.engine.index_ready(self.joint.value):
                    self.status.value = f"<i>building the index of where the {self.joint.label} goes in the recording…</i>"
                # png or sca alone leave the target as it is (a sensor may be moving it)
                moved = change is None or change["owner"] not in (self.png, self.sca, self.method)
                self.status.run(
                    self.engine.set_reach,
                    self.joint.value,
                    self.target if moved else None,
                    png=self.png.value,
                    sca=self.sca.value,
                    method=self.method.value,
                )
            else:
                self.engine.clear_reach(self.joint.value)
        self._show(self.engine.controls)

    def _show(self, controls) -> None:
        """Engine watcher (on the kernel's thread): list every reach, and show this joint's."""
        self.reaching.value = "reaching now: " + (
            ", ".join(
                f"<b>{r.name.replace('_', ' ')}</b> → ({r.target[0]:.0f}, {r.target[1]:.0f}, {r.target[2]:.0f}) cm"
                f"{'' if r.method == 'grip' else PAPERS}"
                for r in controls.reaches
            )
            or "none"
        )
        if self.echo:
            return
        point = self.engine.motion.skeleton.index(self.joint.value)
        mine = [r for r in controls.reaches if r.point == point]
        with self.echo:
            if not mine and controls.reaches:  # set elsewhere on another joint: turn to it
                self.joint.pick(controls.reaches[-1].point)
                mine = controls.reaches[-1:]
            self.active.value = self.pad.active = bool(mine)
            if mine:
                r = mine[0]
                self.pad.x, self.pad.y = float(r.target[0]), float(r.target[1])
                self.z.value, self.png.value, self.sca.value, self.method.value = float(r.target[2]), r.png, r.sca, r.method
