"""The instrument's parameters (DESIGN.md §6): coupling, limiter, decay, excitation and its envelope,
and which joints excite the filters. The sliders come from `PARAMETERS`, the table MIDI plays too."""

from __future__ import annotations

import math

import ipywidgets as widgets

from ..core.excitation import KINDS
from ..core.instrument import PARAMETERS
from .common import Status

__all__ = ["InstrumentControls"]

LABELS = {
    "coupling_horizontal": "coupling ↔", "coupling_vertical": "coupling ↕", "drive": "limiter drive",
    "t60": "decay T60 s", "gain": "filter gain", "master": "master", "radius_cm": "reach cm",
    "attack": "attack s", "release": "release s", "chain_rate": "chain Hz",
}


class InstrumentControls(widgets.VBox):
    """One slider per instrument parameter (logarithmic where it is heard in ratios), the excitation
    kind, and the exciting joints. Changes take effect at the next audio block."""

    def __init__(self, instrument, **kwargs):
        self.instrument = instrument
        self.status = Status()
        self.sliders = {}
        for name, (owner, field, low, high, curve) in PARAMETERS.items():
            value = getattr(getattr(instrument, owner).config, field)
            common = dict(description=LABELS.get(name, name), continuous_update=True, style={"description_width": "100px"})
            if curve == "exp":
                slider = widgets.FloatLogSlider(value=value, base=10, min=math.log10(low), max=math.log10(high), step=0.01, **common)
            else:
                slider = widgets.FloatSlider(value=value, min=low, max=high, step=(high - low) / 200, **common)
            slider.observe(lambda change, name=name: self.status.run(instrument.set_parameter, name, change["new"]), "value")
            self.sliders[name] = slider
        self.kind = widgets.ToggleButtons(options=KINDS, value=instrument.exciter.config.kind, description="excitation")
        self.kind.observe(lambda change: self.status.run(instrument.set_kind, change["new"]), "value")
        skeleton = instrument.skeleton
        names = list(skeleton.aliases) + [n for n in skeleton.names if n not in skeleton.aliases.values()]
        self.joints = widgets.SelectMultiple(options=names, value=[j for j in instrument.exciter.config.joints if j in names],
                                             description="exciting", rows=6)
        self.joints.observe(lambda change: self.status.run(instrument.set_joints, change["new"]), "value")
        super().__init__([*self.sliders.values(), self.kind, self.joints, self.status], **kwargs)
