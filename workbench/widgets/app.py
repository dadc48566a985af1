"""`Workbench`: the whole instrument in one cell — the dancer, its controls, the sound."""

from __future__ import annotations

import ipywidgets as widgets

from ..core.engine import Engine
from ..core.instrument import Instrument
from ..core.model_file import load_model
from ..core.motion import load_motion
from ..core.sensor_mapping import SensorMapping
from .euler_sliders import EulerSliders
from .instrument_controls import InstrumentControls
from .iterations import IterationControls
from .playhead import PlayheadControls
from .reach_controls import ReachControls
from .sensor_panel import SensorPanel
from .sound import BrowserSound
from .view import DancerView

__all__ = ["Workbench"]


class Workbench(widgets.HBox):
    """The 3D view with the sound's Start button on the left, the control panels on the right.

    One engine clock (a thread, 50 fps) drives the motion, the view and the sound, so the kernel stays
    free and the controls can be moved while the dancer moves. Every part is an attribute and can also
    be used on its own: ``engine``, ``instrument``, ``view``, ``sound``, ``playhead``, ``orientation``,
    ``iterations``, ``reach``, ``instrument_controls``, ``sensor``.

    Examples
    --------
    >>> import workbench as wb
    >>> bench = wb.Workbench()            # the bundled model dancing the bundled dance_a
    >>> bench                             # show it; press "Start sound" to hear it
    >>> bench.engine.set_orientation("right_shoulder", euler=(0, 0, -120))
    """

    def __init__(self, motion="deepmimic:dance_a", model=None, ghost: bool = True, start: bool = True, **kwargs):
        model = load_model() if model is None else load_model(model) if isinstance(model, str) else model
        motion = load_motion(motion) if isinstance(motion, str) else motion
        self.engine = Engine(model, motion)
        self.engine.set_iterations(enc=5, int=5)  # the paper's setting, so that a held joint shows
        self.instrument = Instrument(motion.skeleton)
        self.view = DancerView(self.engine, self.instrument, ghost=ghost)
        self.sound = BrowserSound(self.engine, self.instrument)
        self.playhead = PlayheadControls(self.engine)
        self.orientation = EulerSliders(self.engine)
        self.iterations = IterationControls(self.engine)
        self.reach = ReachControls(self.engine)
        self.instrument_controls = InstrumentControls(self.instrument)
        self.sensor = SensorPanel(self.engine, mapping=SensorMapping(self.instrument.bank.config))
        panels = widgets.Accordion(children=[self.playhead, widgets.VBox([self.orientation, self.iterations]), self.reach,
                                             self.instrument_controls, self.sensor],
                                   titles=("recording", "joint orientation", "joint position", "instrument", "live sensor"),
                                   selected_index=1)
        super().__init__([widgets.VBox([self.view, self.sound]), panels], **kwargs)
        if start:
            self.engine.start()
            self.playhead.play.value = True

    def close(self):
        self.engine.stop()
        for part in (self.view, self.sound, self.sensor):
            part.close()
        super().close()
