"""`Workbench`: the whole instrument in one cell — the dancer, its controls, the sound."""

from __future__ import annotations

import ipywidgets as widgets

from ..core.engine import Engine
from ..core.instrument import Instrument
from ..core.instrument.sensor_mapping import SensorMapping
from ..core.model.trained import load_model
from ..core.motion import load_motion
from .camera_panel import CameraPanel
from .common import Line, close_tree, statuses_in
from .euler_sliders import EulerSliders
from .instrument_controls import InstrumentControls
from .iterations import IterationControls
from .joint_selector import JointSelector
from .own_dancer import OwnDancerPanel
from .playhead import PlayheadControls
from .problem_line import ProblemLine
from .reach_controls import ReachControls
from .record_panel import RecordPanel
from .sensor_panel import SensorPanel
from .sound import BrowserSound
from .view import DancerView

__all__ = ["Workbench"]

NOTEBOOKS = "https://github.com/puppeteering-workbench/puppeteering-workbench/tree/main/notebooks"

#: the widths (px) the view's stage and the panel column start from, and the gap between them: side by side
#: where the page is at least `STACKED_BELOW` wide, the panels under the view where it is narrower
STAGE_PX, PANELS_PX, GAP_PX = 420, 340, 12
STACKED_BELOW = STAGE_PX + PANELS_PX + GAP_PX

HEADER = f"""
<style>
.workbench-panels .widget-inline-hbox, .workbench-panels .widget-text, .workbench-panels .widget-dropdown
{{ width: auto; align-self: stretch; min-width: 0; }}
.workbench-panels .widget-toggle-buttons .widget-toggle-button {{ width: auto; }}
.workbench-panels .widget-slider .widget-label {{ white-space: normal; height: auto; line-height: 1.2; }}
/* the dancer stays in sight while the panels are used: the panel column, never taller than the window,
   scrolls on its own, and where the panels stand beside the view (a window wide enough) the view sticks to
   the top of the page as it scrolls (a JupyterLab cell does not let it stick: there the column's own scroll
   does it) */
.workbench-panels {{ max-height: 100vh; overflow-y: auto; overscroll-behavior: contain; }}
@media (min-width: 900px) {{ .workbench-stage {{ position: sticky; top: 0; z-index: 1; }} }}
/* where the panels wrap under the view (a narrow window; a notebook beside JupyterLab's file browser) the
   view is at most half a window tall and the column under it less than half, so that scrolling to the
   column's last control leaves most of the view above it in sight */
.workbench-body {{ container-type: inline-size; }}
@container (max-width: {STACKED_BELOW - 1}px) {{
  .workbench-panels {{ max-height: 45vh; }}
  .workbench-stage {{ max-width: calc(50vh * 4 / 3); }}
}}
</style>
<h2 style="margin:0.2em 0">Puppeteering workbench</h2>
<div>An artificial dancer that a model keeps moving: take hold of one joint and the model moves the rest
of the body around your choice. <b>What to try:</b> click the dancer's hand in the view and drag its red
ball; or open <i>hold a joint</i>, tick the box and drag the ring in the view or move the sliders; press
<b>▶ Start sound</b> to hear the dancer play the instrument around it.
<a href="{NOTEBOOKS}" target="_blank" rel="noopener">Help: the teaching notebooks</a>.</div>
"""


class LoadingLine(Line):
    """ "Loading the model…": shown on its own while the workbench is built (a kernel shows each change
    at once, so the page has something to say before the dancer appears). `puppeteer app` makes one in
    a cell of its own, before the cell that builds the workbench, so that Voila shows it at once."""

    def __init__(self, text: str = ""):
        super().__init__()
        self.add_class("workbench-loading")
        try:
            from IPython import get_ipython
            from IPython.display import display

            if getattr(get_ipython(), "kernel", None) is not None:
                display(self)
        except ImportError:
            pass
        self.say(text)

    def say(self, text: str) -> None:
        self.value = f"<i>{text}</i>" if text else ""


class Workbench(widgets.VBox):
    """The whole instrument in one cell: the dancer in 3D, its sound and the panels that control it.

    A heading with a first step, the 3D view with the sound's Start button, and the control panels:
    beside the view where there is room, below it where there is not. One engine clock (a thread, 50 fps) drives the motion, the view and the sound, so the kernel stays
    free and the controls can be moved while the dancer moves. Every part is an attribute and can also
    be used on its own: ``engine``, ``instrument``, ``view``, ``sound``, ``playhead``, ``orientation``,
    ``iterations``, ``reach``, ``instrument_controls``, ``sensor``, ``record``, ``problems``, ``own_dancer``;
    `play` swaps in another model and recording (your own dancer's).

    Parameters
    ----------
    motion : str, path or Motion
        The recording to dance (`load_motion`'s sources); by default the bundled ``deepmimic:dance_a``.
    model : str, path, Model or None
        A model directory or a loaded `Model`; None: the shipped default.
    ghost : bool
        Show the recording beside the dancer, translucent, so that what the controls change can be seen.
    start : bool
        Start the engine's clock and the playhead at once; off, the dancer stands until started.
    loading : LoadingLine or None
        The line that says what is being loaded; `puppeteer app` shows one in a cell of its own first, so
        that Voila has something to say at once. None: one is made (and shown in a kernel).
    **kwargs
        For the `ipywidgets.VBox` that holds it all (its ``layout``, say).

    Examples
    --------
    >>> import workbench as wb
    >>> bench = wb.Workbench()            # the bundled model dancing the bundled dance_a
    >>> bench                             # show it; press "Start sound" to hear it
    >>> bench.engine.set_orientation("right_shoulder", euler=(0, 0, -120))
    """

    def __init__(
        self,
        motion="deepmimic:dance_a",
        model=None,
        ghost: bool = True,
        start: bool = True,
        loading: LoadingLine | None = None,
        **kwargs,
    ):
        loading = loading or LoadingLine()
        loading.say("loading the model…")
        model = load_model() if model is None else load_model(model) if isinstance(model, str) else model
        loading.say("reading the recording…")
        motion = load_motion(motion) if isinstance(motion, str) else motion
        self.ghost, self.engine, self._panels = ghost, None, None
        self.own_dancer = OwnDancerPanel(play=self.play)  # made once: it holds the training, whatever is played
        super().__init__([], **kwargs)
        self.add_class("workbench")
        self._build(model, motion, start, loading.say)
        loading.say("")  # kept on the page, empty: a page that renders after the cell (Voila) still finds it

    def play(self, model, motion, start: bool = True) -> None:
        """Dance ``motion`` through ``model`` from now on, a skeleton of another size or shape too: the
        engine, the instrument (its cylinder sized to the new dancer) and the panels are built anew around
        them; the view, the sound, the target pad and the downloads are the same widgets, following the new
        dancer (the page draws them anew without loading their code again), and the "your own dancer" panel
        stays. A model that does not fit the
        recording is refused before anything changes."""
        self._build(model, motion, start)

    def _build(self, model, motion, start: bool, say=lambda text: None) -> None:
        """Build the engine and everything that shows or plays it, replacing what there was."""
        engine = Engine(model, motion)  # refuses a model that does not fit the recording, before the old is let go
        engine.set_iterations(enc=5, int=5)  # the paper's setting, so that a held joint shows
        opened = self._panels.selected_index if self._panels is not None else 1
        first = self.engine is None
        if not first:
            self._close_parts(keep=self._loaded())
        self.engine = engine
        say("preparing the instrument…")
        self.instrument = Instrument(motion.skeleton, problems=engine.problems)  # a failing view said on the page
        say("building the panels…")
        if first:
            self.view = DancerView(self.engine, self.instrument, ghost=self.ghost, layout=widgets.Layout(width="100%"))
            self.sound = BrowserSound(self.engine, self.instrument)
        else:
            self.view.follow(self.engine, self.instrument)
            self.sound.follow(self.engine, self.instrument)
        pad, download, tracker = (None, None, None) if first else (self.reach.pad, self.record.download, self.camera.tracker)
        self.playhead = PlayheadControls(self.engine)
        self.orientation = EulerSliders(self.engine)
        self.iterations = IterationControls(self.engine)
        self.reach = ReachControls(self.engine, pad=pad)
        self.instrument_controls = InstrumentControls(self.instrument)
        self.sensor = SensorPanel(self.engine, mapping=SensorMapping(self.instrument.bank.config))
        self.camera = CameraPanel(self.engine, tracker=tracker)
        self.record = RecordPanel(self.engine, self.instrument, download=download)
        self.camera.taps.append(self.record.on_landmarks)  # a take keeps what the camera tracked
        self.problems = ProblemLine(self.engine)
        self._panels = widgets.Accordion(
            children=[
                self.playhead,
                widgets.VBox([self.orientation, self.iterations]),
                self.reach,
                self.instrument_controls,
                self.sensor,
                self.camera,
                self.record,
                self.own_dancer,
            ],
            titles=(
                "the recording (playhead)",
                "hold a joint (orientation control)",
                "reach for a target (position control)",
                "the instrument",
                "live sensor",
                "camera (your body steers)",
                "record and download",
                "your own dancer",
            ),
            selected_index=opened,
            layout=widgets.Layout(flex=f"1 1 {PANELS_PX}px", min_width="240px", max_width="560px"),
        )
        self._panels.add_class("workbench-panels")
        self.problems.follow(
            (title, statuses_in(panel)) for title, panel in zip(self._panels.titles, self._panels.children)
        )  # a refusal beside the control and at the top of the page
        stage = widgets.VBox(
            [self.view, self.sound, self._stage_strip()], layout=widgets.Layout(flex=f"3 1 {STAGE_PX}px", min_width="240px")
        )
        stage.add_class("workbench-stage")  # what the view's stage mode shows full screen
        body = widgets.Box(
            [stage, self._panels],
            layout=widgets.Layout(
                display="flex", flex_flow="row wrap", align_items="flex-start", width="100%", grid_gap=f"{GAP_PX}px"
            ),
        )
        body.add_class("workbench-body")
        self.children = [Line(HEADER), self.problems, body]
        if start:
            say("starting the dancer…")
            self.engine.start()
            self.playhead.play.value = True

    def _stage_strip(self) -> widgets.HBox:
        """The main controls in one line, shown only in the view's stage mode (full screen): hold a joint,
        reach with one, each linked to its panel's own control."""
        skeleton = self.engine.motion.skeleton
        hold = widgets.Checkbox(
            description="hold",
            indent=False,
            layout=widgets.Layout(width="auto"),
            tooltip="Take hold of the joint beside: drag the ring at the red box's end to turn it.",
        )
        held = JointSelector(
            skeleton, self.orientation.joint.value, joints_only=True, description="", layout=widgets.Layout(width="150px")
        )
        reach = widgets.Checkbox(
            description="reach",
            indent=False,
            layout=widgets.Layout(width="auto"),
            tooltip="Pull the joint beside toward the red ball: drag the ball to move the target.",
        )
        reaching = JointSelector(skeleton, self.reach.joint.value, description="", layout=widgets.Layout(width="150px"))
        for mine, theirs in (
            (hold, self.orientation.active),
            (held, self.orientation.joint),
            (reach, self.reach.active),
            (reaching, self.reach.joint),
        ):
            widgets.link((theirs, "value"), (mine, "value"))
        strip = widgets.HBox(
            [hold, held, reach, reaching], layout=widgets.Layout(align_items="center", grid_gap="8px", flex_flow="row wrap")
        )
        strip.add_class("workbench-stage-strip")
        return strip

    def _loaded(self) -> tuple:
        """The parts with browser code of their own, which the page loads once: they go from dancer to
        dancer, where new ones could fail on a busy page (anywidget gives each two seconds to load)."""
        return (self.view, self.sound, self.reach.pad, self.record.download, self.camera.tracker)

    def _close_parts(self, keep=()) -> None:
        """Stop the engine and close what was built around it but ``keep`` (and the "your own dancer" panel)."""
        self.engine.stop()
        for part in self.children:
            close_tree(part, keep=(self.own_dancer, *keep))

    def close(self):
        self._close_parts()
        self.own_dancer.close()
        super().close()
