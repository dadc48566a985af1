"""Recording a performance on the page: Record / Stop, then the take as downloads (BVH, WAV, session, GIF,
and the camera's keypoints when it steered: never its pictures).

A take is recorded by `LiveRecorder` into a temporary folder that the panel owns (removed on `close`):
the files grow while the dancer moves and stay valid at every moment. Its sound comes from an instrument
of its own that shares the live instrument's settings (and follows its exciting joints), so the WAV is
the instrument played by the recorded motion, with every change made during the take, whether or not a
page is listening — and the live instrument's filters, played by the browser sound or the sound card,
are never rendered from a second place. A Voila page cannot reach the kernel's files, so a download
sends the file's bytes to the page (`Download`, ``js/download.js``), which saves them.
"""

from __future__ import annotations

import importlib.util
import math
import shutil
import tempfile
import threading
import time
from pathlib import Path

import anywidget
import ipywidgets as widgets

from ..core.errors import ExportError
from ..core.instrument import Instrument
from ..core.motion import load_motion
from ..core.motion.animation import save_animation
from ..core.performance.recording import LiveRecorder
from ..devices.audio import LiveSound
from .common import KernelThread, Line, Status, bundle

__all__ = ["Download", "RecordPanel"]

#: what each download is: file in the take's folder, suffix of the saved name, MIME type, button label
FILES = {
    "motion": ("motion.bvh", "bvh", "application/octet-stream", "motion (BVH)"),
    "sound": ("audio.wav", "wav", "audio/wav", "sound (WAV)"),
    "session": ("session.json", "json", "application/json", "session (JSON)"),
    "animation": ("motion.gif", "gif", "image/gif", "animation (GIF)"),
    "landmarks": ("landmarks.csv", "csv", "text/csv", "camera's keypoints (CSV)"),
}
GIF_PICTURES = 300  # at most this many pictures in a GIF, so that making one takes seconds, not minutes


class Download(anywidget.AnyWidget):
    """Saves files in the browser: `save` sends the bytes, the page clicks a download link for them."""

    _esm = bundle("download.js")

    def save(self, data: bytes, name: str, mime: str) -> None:
        self.send({"type": "download", "name": name, "mime": mime}, [data])


class RecordPanel(widgets.VBox):
    """A Record / Stop toggle, a line saying what is recorded and for how long, and after Stop the take's
    downloads: motion (BVH), sound (WAV), session (JSON), where matplotlib is installed animation (GIF),
    and the camera's keypoints (CSV) when its frames came (`on_landmarks`). A new take replaces the last
    one. Failures (a full disk) show in the panel; the dancer goes on.
    """

    what = "the recording"

    def __init__(self, engine, instrument, download: Download | None = None, **kwargs):
        self.engine, self.instrument = engine, instrument
        self.kernel = KernelThread()
        self.folder = tempfile.TemporaryDirectory(prefix="workbench-takes-")
        self.take, self.frames = 0, 0
        self._recorder = self._ticker = None
        # a frame of the take is recorded whole (its motion and its sound) or not at all: the end of a take
        # waits for a frame on its way, so the files never differ by the frame a stop cut in two
        self._frame_lock = threading.Lock()
        self.toggle = widgets.ToggleButton(description="● Record")
        self.toggle.add_class("workbench-record")
        self.line = Line("Nothing recorded yet: Record keeps the dancer's motion, its sound and your controls.")
        self.status = Status()
        self.download = download or Download()  # the workbench hands it from dancer to dancer (`Workbench._loaded`)
        gif = importlib.util.find_spec("matplotlib") is not None
        self.buttons = {}
        for kind, (_, suffix, _, label) in FILES.items():
            if kind == "animation" and not gif:
                continue
            button = widgets.Button(description=f"⬇ {label}", tooltip=f"Save this take's {label} in your downloads.")
            button.add_class(f"workbench-download-{suffix}")
            button.on_click(lambda _, kind=kind: self.save(kind))
            self.buttons[kind] = button
        extra = [] if gif else [Line("animation (GIF): <code>pip install matplotlib</code>")]
        self.downloads = widgets.HBox(
            [*self.buttons.values(), *extra], layout=widgets.Layout(display="none", flex_flow="row wrap")
        )
        self._show_toggle()
        self.toggle.observe(lambda change: self.record() if change["new"] else self.stop(), "value")
        super().__init__([self.toggle, self.line, self.downloads, self.status, self.download], **kwargs)

    @property
    def take_folder(self) -> Path:
        return Path(self.folder.name) / f"take{self.take}"

    def record(self) -> None:
        """Start a new take (the last take's files are replaced)."""
        if self._recorder is not None:
            return
        self.downloads.layout.display = "none"
        self.take += 1
        self.frames, self._began, self._name = 0, time.monotonic(), time.strftime("performance-%Y%m%d-%H%M%S")
        if not self._run(self._start, "starting the recording"):
            self.toggle.value = False
            self.line.value = f"Take {self.take} could not start."
            return
        self._show_toggle()
        self._ticker = self.kernel.every(1.0, self._show_progress)
        self._show_progress()
        self.toggle.value = True  # when called from code; the toggle's own click finds the take running

    def _start(self) -> None:
        shutil.rmtree(Path(self.folder.name) / f"take{self.take - 1}", ignore_errors=True)  # the last take's files
        live = self.instrument
        self._take_instrument = Instrument(live.skeleton, live.bank.config, live.exciter.config)
        self._take_sound = LiveSound(self.engine, self._take_instrument)  # not started: it only feeds the recorder
        # one listener feeds the take's motion and its sound, so that they start on the same frame
        self._recorder = LiveRecorder(self.engine, self.take_folder, self._take_sound, listen=False)
        self.engine.add_listener(self.on_frame)

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener (the clock's thread; touches no widget): one frame of the take, motion and sound."""
        with self._frame_lock:
            recorder = self._recorder
            if recorder is None:  # the take ended while this frame was on its way
                return
            self._take_instrument.play_as(self.instrument)  # the take plays as the live instrument is set now
            recorder.on_frame(index, rotations, positions)
            self._take_sound.on_frame(index, rotations, positions)
            self.frames += 1

    def on_landmarks(self, points, t: float) -> None:
        """A camera frame (17 × x, y, confidence; ``t`` on the kernel's monotonic clock), kept in the take
        if one is being recorded."""
        with self._frame_lock:
            if self._recorder is not None:
                self._recorder.on_landmarks(points, t)

    def stop(self) -> None:
        """End the take; offer its files, or say that nothing was recorded."""
        with self._frame_lock:
            recorder, self._recorder = self._recorder, None
        if recorder is None:
            return
        self.engine.remove_listener(self.on_frame)
        self._ticker.cancel()
        self.toggle.value = False
        self._show_toggle()
        if not self._run(recorder.stop, "finishing the recording"):
            self.line.value = f"Take {self.take} failed; nothing to download."
        elif recorder.bvh.frames == 0:
            self.line.value = (
                f"Nothing was recorded in take {self.take}: the dancer was not moving. Press Record while it dances."
            )
        else:
            frames = self.frames = recorder.bvh.frames  # the frames the files hold
            seen = recorder.landmarks.rows if recorder.landmarks is not None else 0
            self.buttons["landmarks"].layout.display = None if seen else "none"
            camera = f", and {seen} pictures' keypoints from the camera" if seen else ""
            self.line.value = (
                f"Take {self.take}: {frames / self.engine.motion.fps:.1f} s, {frames} frames of motion, "
                f"sound and controls{camera}. Save them:"
            )
            self.downloads.layout.display = "flex"

    def save(self, kind: str) -> None:
        """Send one of the take's files to the browser, which saves it in its downloads."""
        file, suffix, mime, label = FILES[kind]

        def send():
            path = self.take_folder / file
            if kind == "animation" and not path.exists():
                self.status.value = "Making the animation…"
                motion = load_motion(self.take_folder / "motion.bvh")
                every = max(2, math.ceil(motion.n_frames / GIF_PICTURES))
                save_animation(motion.positions(), motion.skeleton, path, motion.fps, every)
            self.download.save(path.read_bytes(), f"{self._name}.{suffix}", mime)

        self._run(send, f"saving the {label}")

    def _run(self, action, doing: str) -> bool:
        """Run ``action``; a failure shows in the status line (never in the kernel's log). Whether it ran."""

        def checked():
            try:
                action()
            except OSError as exc:  # a full disk, a folder gone
                raise ExportError(f"{doing} failed: {exc}") from None

        return self.status.run(checked)

    def _show_toggle(self) -> None:
        if self._recorder is None:
            self.toggle.description, self.toggle.button_style = "● Record", ""
            self.toggle.tooltip = "Record the dancer's motion, its sound and your controls until you press Stop."
        else:
            self.toggle.description, self.toggle.button_style = "■ Stop", "danger"
            self.toggle.tooltip = "Stop recording and offer this take's files for download."

    def _show_progress(self) -> None:
        seconds = int(time.monotonic() - self._began)
        replaced = f" (take {self.take - 1}'s downloads are replaced)" if self.take > 1 else ""
        idle = "" if self.engine.running else " The dancer is not moving: start it to record."
        self.line.value = (
            f"● Recording take {self.take}{replaced}: motion, sound and controls, {seconds} s, {self.frames} frames.{idle}"
        )

    def close(self):
        self.stop()
        self.folder.cleanup()
        super().close()
