"""What the widget components share: where the bundled front ends are, how a control reports a value the
engine refused (in the panel, not as a traceback in the kernel's log), and how a change that happens on
another thread (the engine's clock, the sensor, MIDI, OSC) reaches a widget: on the kernel's thread."""

from __future__ import annotations

import asyncio
import html
import math
import threading
import time
from collections import deque
from pathlib import Path

import ipywidgets as widgets
import traitlets

from ..core.errors import WorkbenchError

#: the colour of what went wrong, wherever the page says it
RED = "#b00020"

#: the front ends bundled from js/ by the package's build hook (npm run build)
STATIC = Path(__file__).parent / "static"


def bundle(name: str) -> str:
    """One widget's browser code (``static/NAME``, built by hatch_build.py), as text. Given a path instead,
    anywidget watches the file for changes and its watch holds every widget ever made, so that none of
    them (nor the engine each shows) could be collected."""
    path = STATIC / name
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: the widgets' browser code is built when the package is "
            "installed (pip install -e .) or by `npm run build`"
        )
    return path.read_text(encoding="utf-8")


def close_tree(widget: widgets.Widget, keep=()) -> None:
    """Close ``widget`` and every widget inside it but those in ``keep``: each part's own ``close`` stops
    what it runs (a view's frames, a panel's thread), and none is left behind in the kernel (its layout
    and style are widgets of their own, which ipywidgets keeps until they are closed too)."""
    for child in getattr(widget, "children", ()):
        if child not in keep:
            close_tree(child, keep)
    for part in (getattr(widget, "layout", None), getattr(widget, "style", None)):
        if isinstance(part, widgets.Widget):
            part.close()
    widget.close()


class KernelThread:
    """Hands calls made on other threads to the kernel's event loop, the only thread that touches widgets.

    Made on the kernel's thread (when a widget is made). ``call_latest(key, fn, *args)`` keeps only the
    newest call per key while one is pending, so a sensor at 100 Hz cannot flood a busy kernel. Outside
    a kernel (a script, a test) there is no loop, and calls run at once.
    """

    def __init__(self):
        self.thread = threading.get_ident()
        try:
            self.loop = asyncio.get_running_loop()
        except RuntimeError:
            self.loop = None
        self._latest: dict = {}
        self._lock = threading.Lock()

    @property
    def here(self) -> bool:
        """Whether the caller may touch widgets now (it is on the kernel's thread, or there is no kernel)."""
        return self.loop is None or threading.get_ident() == self.thread

    def call(self, fn, *args) -> None:
        if self.here:
            fn(*args)
            return
        try:
            self.loop.call_soon_threadsafe(fn, *args)
        except RuntimeError:  # the kernel is shutting down: nothing is left to show it
            pass

    def call_latest(self, key, fn, *args) -> None:
        if self.here:
            fn(*args)
            return
        with self._lock:
            pending = key in self._latest
            self._latest[key] = (fn, args)
        if not pending:
            self.call(self._run_latest, key)

    def _run_latest(self, key) -> None:
        with self._lock:
            fn, args = self._latest.pop(key)
        fn(*args)

    def every(self, seconds: float, fn) -> "Repeat":
        """Call ``fn()`` on the kernel's thread every ``seconds`` until the returned handle is cancelled."""
        return Repeat(self, seconds, fn)


class Repeat:
    """A repeating call on the kernel's event loop (no thread of its own); `cancel` ends it."""

    def __init__(self, kernel: KernelThread, seconds: float, fn):
        self.kernel, self.seconds, self.fn = kernel, seconds, fn
        self.cancelled = False
        self._handle = None
        self._timer: threading.Timer | None = None
        self.kernel.call(self._schedule)

    def _schedule(self) -> None:
        if self.cancelled:
            return
        if self.kernel.loop is not None:
            self._handle = self.kernel.loop.call_later(self.seconds, self._tick)
        else:  # no kernel: a plain timer thread stands in for the loop
            self._timer = threading.Timer(self.seconds, self._tick)
            self._timer.daemon = True
            self._timer.start()

    def _tick(self) -> None:
        if self.cancelled:
            return
        try:
            self.fn()
        finally:
            self._schedule()

    def cancel(self) -> None:
        self.cancelled = True
        for h in (self._handle, self._timer):
            if h is not None:
                h.cancel()


class Echo:
    """Marks the time a widget sets its own values (showing the engine's state, or undoing a refused
    change): what its observers see meanwhile is its own echo, not a person's change. ``with self.echo:``
    around the setting, ``if self.echo.hears(change): return`` in the observers; it nests. Kernel thread
    only, as every widget (docs/design.md, Threads)."""

    #: how many of the values last set here on a slider, and for how long (s), its page may still send back snapped
    KEPT, KEPT_S = 16, 1.0

    def __init__(self):
        self._depth = 0
        self._shown: dict = {}  # slider -> (time, value) of the values last set on it here

    def __bool__(self) -> bool:
        return self._depth > 0

    def hears(self, change=None) -> bool:
        """Whether ``change`` is an echo: made while the widget sets its values, or a slider's page sending
        back one of the values set here (`KEPT`, within `KEPT_S`) snapped to the slider's step. ipywidgets' slider views do
        that a few ms later, in order, so that during a stream of values the snap of an older one comes
        after newer ones; taken for a person's move, it set the engine back to a rounded copy of a target
        that a camera had moved on from (docs/results.md). Snapped: within half a step (in the exponent, for
        a log slider); a person's move is a step or more, and later a move back to such a value too."""
        owner = change["owner"] if change else None
        slider = isinstance(owner, (widgets.FloatSlider, widgets.FloatLogSlider))
        now = time.monotonic()
        if self._depth > 0:
            if slider:
                self._shown.setdefault(owner, deque(maxlen=self.KEPT)).append((now, change["new"]))
            return True
        return slider and any(
            now - at <= self.KEPT_S and _within_half_a_step(owner, value, change["new"])
            for at, value in self._shown.get(owner, ())
        )

    def __enter__(self) -> "Echo":
        self._depth += 1
        return self

    def __exit__(self, *exc) -> None:
        self._depth -= 1


def _within_half_a_step(slider, a: float, b: float) -> bool:
    if isinstance(slider, widgets.FloatLogSlider):
        if a <= 0 or b <= 0:
            return False
        a, b = math.log(a, slider.base), math.log(b, slider.base)
    return abs(a - b) <= slider.step / 2 + 1e-9


class Line(widgets.HTML):
    """A line of text on the page (an empty tooltip: without one the page shows "null" on hover)."""

    def __init__(self, value: str = "", tooltip: str = "", **kwargs):
        super().__init__(value, tooltip=tooltip, **kwargs)


class Status(Line):
    """A line under a control: empty while all is well, the message when a value or an action was refused.
    The message is also its ``problem`` (plain text, kernel side only), which the page's problem line
    repeats (`ProblemLine.follow`): a refusal is seen beside the control and at the top of the page."""

    problem = traitlets.Unicode("")

    def failed(self, message: str, then: str = "") -> None:
        """Say ``message``, in red, and ``then`` after it (what still holds: not a problem)."""
        self.problem = message
        self.value = f"<span style='color:{RED}'>{html.escape(message)}</span>{html.escape(then)}"

    def clear(self, shown: str = "") -> None:
        """All is well again (``shown``: what the line says meanwhile)."""
        self.problem, self.value = "", shown

    def run(self, action, *args, **kwargs) -> bool:
        """Call ``action``; show a refusal instead of raising. Returns whether it was applied."""
        try:
            action(*args, **kwargs)
        except WorkbenchError as exc:
            self.failed(str(exc))
            return False
        self.clear()
        return True


def statuses_in(widget: widgets.Widget):
    """Every `Status` line in ``widget``'s tree, in the order the page shows them."""
    if isinstance(widget, Status):
        yield widget
    for child in getattr(widget, "children", ()):
        yield from statuses_in(child)
