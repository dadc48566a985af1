"""Euler sliders for joint orientation control (docs/design.md §4): degrees, the sequence shown beside them."""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np

from ..core.quat import quat_to_euler
from .common import Echo, KernelThread, Line, Status
from .joint_selector import JointSelector

__all__ = ["EulerSliders"]


class EulerSliders(widgets.VBox):
    """Hold a joint at the orientation of three Euler angles (intrinsic ``order``); Reset returns to 0.

    The checkbox switches the control on and off. When the engine's orientation is set elsewhere (OSC,
    the sensor), the sliders move to show it.
    """

    def __init__(self, engine, order: str = "XYZ", joint: str = "right_shoulder", **kwargs):
        self.engine, self.order = engine, order
        self.active = widgets.Checkbox(
            value=False,
            description="hold this joint",
            indent=False,
            tooltip="Tick to take hold of the joint: the model moves the rest of the body around the orientation you set.",
        )
        self.joint = JointSelector(engine.motion.skeleton, joint, joints_only=True, tooltip="Which joint to hold.")
        self.sliders = [
            widgets.FloatSlider(
                value=0.0,
                min=-180.0,
                max=180.0,
                step=1.0,
                description=f"turn {axis} °",
                continuous_update=True,
                readout_format=".0f",
                tooltip=f"Turn of the joint about its {axis} axis, degrees (−180 … 180), relative to its parent.",
            )
            for axis in order
        ]
        self.reset = widgets.Button(
            description="reset angles", tooltip="All three angles back to 0°.", layout=widgets.Layout(width="110px")
        )
        self.status = Status()
        self.echo = Echo()
        turns = ", then ".join(order)
        super().__init__(
            [
                widgets.HBox([self.active, self.joint], layout=widgets.Layout(flex_flow="row wrap")),
                Line(f"degrees, turned about {turns} in that order (Euler {order}, intrinsic)"),
                *self.sliders,
                self.reset,
                self.status,
            ],
            **kwargs,
        )
        for w in (self.active, self.joint, *self.sliders):
            w.observe(self._apply, "value")
        self.reset.on_click(self._reset)
        kernel = KernelThread()
        engine.watch(lambda controls: kernel.call_latest(self._show, self._show, controls))

    @property
    def euler(self) -> tuple[float, float, float]:
        return tuple(s.value for s in self.sliders)

    def _apply(self, change=None) -> None:
        if self.echo.hears(change):
            return
        with self.echo:  # what the engine tells its watchers now is this change itself
            if self.active.value:
                self.status.run(self.engine.set_orientation, self.joint.value, euler=self.euler, order=self.order)
            elif self.engine.controls.orientation is not None:
                self.engine.clear_orientation()

    def _reset(self, button=None) -> None:
        with self.echo:
            for s in self.sliders:
                s.value = 0.0
        self._apply()

    def _show(self, controls) -> None:
        """Engine watcher: show an orientation that was set elsewhere (OSC, the sensor, code)."""
        if self.echo:
            return
        o = controls.orientation
        with self.echo:
            self.active.value = o is not None
            if o is not None:
                self.joint.pick(o.joint)
                angles = np.atleast_1d(quat_to_euler(o.quat, self.order)).reshape(-1)
                for s, a in zip(self.sliders, angles):
                    if abs(s.value - a) > 0.5:
                        s.value = float(np.round(a))
