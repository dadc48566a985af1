"""The instrument's parameters (docs/design.md §6): coupling, limiter, decay, excitation and its envelope,
and which joints excite the filters. The sliders come from `PARAMETERS`, the table MIDI and OSC play too."""

from __future__ import annotations

import math

import ipywidgets as widgets
import traitlets

from ..core.instrument import PARAMETERS
from .common import Echo, KernelThread, Line, Status

__all__ = ["InstrumentControls"]

KIND_LABELS = (("single strike", "impulse"), ("chain of strikes", "chain"), ("breathing noise", "noise"))


def playing_options(skeleton) -> list[tuple[str, str]]:
    """(plain words, name) of each point that can play: the roles the skeleton maps (their common names),
    or, for a skeleton without them, its own points but the end sites."""
    if skeleton.aliases:
        return [(name.replace("_", " "), name) for name in skeleton.aliases]
    return [(name, name) for name in skeleton.names if not name.endswith("_end")]


class JointChecks(widgets.GridBox):
    """A tick box for each joint that can play, all in sight at once; ``value`` is the names ticked."""

    value = traitlets.Tuple()

    def __init__(self, skeleton, **kwargs):
        self.options = playing_options(skeleton)
        self.boxes = {
            name: widgets.Checkbox(
                value=False,
                description=label,
                indent=False,
                layout=widgets.Layout(width="auto"),
                tooltip=f"Tick: the dancer's {label} strikes the filters it comes near.",
            )
            for label, name in self.options
        }
        super().__init__(
            list(self.boxes.values()),
            layout=widgets.Layout(grid_template_columns="repeat(auto-fill, minmax(120px, 1fr))", grid_gap="0 8px"),
            **kwargs,
        )
        self._echo = Echo()
        for box in self.boxes.values():
            box.observe(self._ticked, "value")
        self.observe(self._shown, "value")

    def _ticked(self, change) -> None:
        if not self._echo:
            self.value = tuple(name for name, box in self.boxes.items() if box.value)

    def _shown(self, change) -> None:
        with self._echo:
            for name, box in self.boxes.items():
                box.value = name in change["new"]


class InstrumentControls(widgets.VBox):
    """One slider per instrument parameter (logarithmic where it is heard in ratios), the excitation
    kind, the exciting joints and a reset. Changes take effect at the next audio block; changes made
    elsewhere (MIDI, OSC, code) show here too."""

    def __init__(self, instrument, **kwargs):
        self.instrument = instrument
        self.status = Status()
        self.sliders = {}
        common = dict(continuous_update=True, style={"description_width": "130px"})
        for name, p in PARAMETERS.items():
            value = instrument.parameter(name)
            if p.curve == "exp":
                slider = widgets.FloatLogSlider(
                    value=value,
                    base=10,
                    min=math.log10(p.low),
                    max=math.log10(p.high),
                    step=0.01,
                    description=p.label,
                    tooltip=p.tooltip,
                    **common,
                )
            else:
                slider = widgets.FloatSlider(
                    value=value,
                    min=p.low,
                    max=p.high,
                    step=(p.high - p.low) / 200,
                    description=p.label,
                    tooltip=p.tooltip,
                    **common,
                )
            slider.observe(
                lambda change, name=name: self._set(instrument.set_parameter, name, change["new"], change=change), "value"
            )
            self.sliders[name] = slider
        self.kind = widgets.ToggleButtons(
            options=KIND_LABELS,
            value=instrument.exciter.config.kind,
            description="strike with",
            tooltips=[
                "One impulse when a joint comes near a filter.",
                "A few impulses in a row when a joint comes near.",
                "Pink noise that swells while a joint stays near and fades after.",
            ],
            tooltip="How a joint that comes near a filter excites it.",
        )
        self.kind.observe(lambda change: self._set(instrument.set_kind, change["new"]), "value")
        self.joints = JointChecks(instrument.skeleton)
        self.joints.observe(lambda change: self._set(instrument.set_joints, change["new"]), "value")
        self.reset = widgets.Button(
            description="reset instrument",
            icon="undo",
            layout=widgets.Layout(width="160px"),
            tooltip="Every parameter, the excitation and the playing joints back to their start, the filters silenced.",
        )
        self.reset.on_click(lambda button: self._set(instrument.reset))
        self.note = Line()
        self.echo = Echo()
        super().__init__(
            [
                *self.sliders.values(),
                self.kind,
                Line("joints that play (none: the filters only ring out):"),
                self.joints,
                self.note,
                self.reset,
                self.status,
            ],
            **kwargs,
        )
        self._show(instrument)
        kernel = KernelThread()
        instrument.watch(lambda inst: kernel.call_latest(self._show, self._show, inst))

    def _set(self, action, *args, change=None) -> None:
        if not self.echo.hears(change):
            self.status.run(action, *args)

    def _show(self, instrument) -> None:
        """Instrument watcher (on the kernel's thread): show its state, whoever changed it."""
        with self.echo:
            for name, slider in self.sliders.items():
                slider.value = instrument.parameter(name)
            self.kind.value = instrument.exciter.config.kind
            points = set(instrument.points)
            self.joints.value = tuple(v for _, v in self.joints.options if instrument.skeleton.index(v) in points)
            self.note.value = "" if points else "<i>no joint plays: the filters only ring out; choose joints to strike them</i>"
