"""Your own dancer (issue #15): read a BVH, check what the workbench found in it, train on it, play it.

Upload a file or give its path; the panel shows the role table (each role's joint can be changed), the
unit and up axis found (each can be overridden), the body's height, the frames and a still of the
skeleton. Train runs `puppeteer train` in a process of its own (`TrainingProcess`: lower priority, one
torch thread), so that the kernel stays free and the dancer keeps playing the current model; the panel
follows its progress file on the kernel's event loop. Cancel keeps the last checkpoint and Train again
resumes from it. Play hands the new model and recording to the workbench, which rebuilds around them.
Whatever goes wrong is said on the panel, naming the file; what was loaded or trained before is kept.
"""

from __future__ import annotations

import html
import math
import tempfile
import threading
from pathlib import Path

import ipywidgets as widgets
import numpy as np

from ..core.errors import NotInstalledError, WorkbenchError, require_torch
from ..core.model.trained import CHECKPOINT_NAME, load_model
from ..core.motion import load_motion
from ..core.motion.bvh import UNITS, UP_AXES
from ..core.motion.roles import ROLES, body_height
from ..core.performance.perform import worst_tremor
from ..core.training import duration_in_words
from ..core.training.process import TrainingProcess, lowered_priority
from .common import RED, Echo, KernelThread, Line, Status

__all__ = ["OwnDancerPanel"]

#: epochs of "a quick try", with no alignment measured after it: a model that plays and answers both controls
#: in a minute or two (five minutes of mocap: 79 s, validating 6.2 cm; models/README.md), not a good one
QUICK_EPOCHS = 20
LENGTHS = (("as long as the data needs", "full"), (f"a quick try ({QUICK_EPOCHS} epochs)", "quick"))


def skeleton_svg(motion, frame: int | None = None, size: int = 220) -> str:
    """One frame of ``motion`` seen from the front as inline SVG: bones as lines, role joints as dots
    (the dancer's right red, left blue), each dot's tooltip its role and joint."""
    skeleton = motion.skeleton
    frame = motion.n_frames // 2 if frame is None else frame
    points = motion.positions()[frame]
    aliases = skeleton.aliases
    if "left_hip" in aliases and "right_hip" in aliases:  # the dancer's left is the viewer's right
        left = points[skeleton.index("left_hip")] - points[skeleton.index("right_hip")]
        left[1] = 0.0
        left = left / (np.linalg.norm(left) or 1.0)
    else:
        left = np.array([0.0, 0.0, 1.0])
    x, y = points @ left, -points[:, 1]
    span = max(np.ptp(x), np.ptp(y), 1.0)
    scale = (size - 20) / span
    sx, sy = (x - x.min()) * scale + 10 + (size - 20 - np.ptp(x) * scale) / 2, (y - y.min()) * scale + 10
    lines = [
        f"<line x1='{sx[p]:.1f}' y1='{sy[p]:.1f}' x2='{sx[c]:.1f}' y2='{sy[c]:.1f}'/>"
        for c, p in enumerate(skeleton.parents)
        if p >= 0
    ]
    dots = []
    for role, own in motion.roles.joints.items():
        i = skeleton.names.index(own)
        colour = "#d33" if role.startswith("right") else "#36c" if role.startswith("left") else "#222"
        dots.append(
            f"<circle cx='{sx[i]:.1f}' cy='{sy[i]:.1f}' r='3.5' fill='{colour}'>"
            f"<title>{html.escape(role.replace('_', ' '))}: {html.escape(own)}</title></circle>"
        )
    return (
        f"<svg class='workbench-skeleton' width='{size}' height='{size}' viewBox='0 0 {size} {size}' "
        f"style='background:#fafafa;border:1px solid #ddd'><g stroke='#888' stroke-width='2'>{''.join(lines)}</g>"
        f"{''.join(dots)}</svg><div><small>frame {frame} from the front: the dancer's right in red, left in blue"
        f"</small></div>"
    )


def curves_svg(history: list[dict], max_epochs: int, width: int = 320, height: int = 150) -> str:
    """The training's learning curves as inline SVG: the training loss (of the positions) and the
    validation error (cm) per epoch, each on its own scale, the axis to max_epochs."""
    pad = 28
    epochs = [row["epoch"] for row in history]
    curves = [
        ("training loss", "#36c", [row.get("position", math.nan) for row in history]),
        ("validation error (cm)", "#d33", [row.get("val_position_cm", math.nan) for row in history]),
    ]
    parts = [
        f"<rect x='{pad}' y='6' width='{width - 2 * pad}' height='{height - pad - 6}' fill='none' stroke='#ccc'/>",
        f"<text x='{width / 2}' y='{height - 6}' text-anchor='middle'>epoch (of {max_epochs})</text>",
    ]
    for k, (name, colour, values) in enumerate(curves):
        values = np.asarray(values, dtype=float)
        shown = values[np.isfinite(values)]
        if not len(shown):
            continue
        top = float(shown.max()) or 1.0
        xs = [pad + (width - 2 * pad) * e / max(max_epochs, 1) for e in epochs]
        ys = [6 + (height - pad - 6) * (1 - v / top) for v in values]
        path = " ".join(f"{a:.1f},{b:.1f}" for a, b, v in zip(xs, ys, values) if np.isfinite(v))
        parts.append(f"<polyline points='{path}' fill='none' stroke='{colour}' stroke-width='2'/>")
        parts.append(
            f"<text x='{width - pad - 4}' y='{20 + 14 * k}' text-anchor='end' fill='{colour}'>{name}: "
            f"{shown[-1]:.3g} (from {top:.3g})</text>"
        )
    return f"<svg class='workbench-curves' width='{width}' height='{height}' style='font:11px sans-serif'>{''.join(parts)}</svg>"


def card_words(card: dict) -> str:
    """A trained model's card in plain words."""
    v = card["metrics"]["validation"] or {}
    stopped = ", stopping early when the validation error had stopped improving" if card.get("stopped_early") else ""
    return (
        f"Trained {card['epochs']} epochs in {duration_in_words(card['wall_time_s'])}{stopped}; kept epoch "
        f"{card['best_epoch']}, which validated best. On the end of the recording, which it never trained on, the "
        f"dancer's joints are on average {v.get('position_error_cm', math.nan):.1f} cm from where the recording has "
        f"them, turned {v.get('rotation_error_deg', math.nan):.0f}° from the recording's.{_controls_words(card.get('engine'))}"
    )


def _controls_words(engine: dict | None) -> str:
    """What training measured of the body under a held joint or a reach (`perform.alignment_for`), in words."""
    if engine is None:
        return " A quick try is not played under the controls after training: it answers them, perhaps less steadily."
    figures = engine.get("acceleration_ratio")
    if not figures:
        return ""
    if engine["align"] is None:
        return f" Under a held joint or a reach its body moves at most {worst_tremor(figures):.1f} times as sharply as the recording."
    return (
        f" Under a held joint or a reach its body trembled, up to {worst_tremor(figures):.1f} times as sharply as the recording:"
        " the workbench steadies it, and the body answers a control a little later."
    )


WIDE = {"description_width": "80px"}  # the panel's labels, one width


class _FileReader:
    """The panel's first half: the dancer's file read (upload or path, unit and up axis), its summary and
    still, and the role table; a file that cannot be used is said, and what was read before is kept."""

    def _reader_rows(self) -> list:
        """The reader's widgets, made and wired; the rows they take in the panel."""
        self.upload = widgets.FileUpload(
            accept=".bvh",
            multiple=False,
            description="upload a BVH",
            tooltip="A BVH file of a humanoid dancer, from any motion-capture system.",
        )
        self.upload.add_class("workbench-own-upload")
        self.file = widgets.Text(
            placeholder="or a path on this computer: my_dance.bvh",
            layout=widgets.Layout(flex="1 1 auto"),
            tooltip="The path of a BVH file on the computer that runs the workbench; then press read.",
        )
        self.read = widgets.Button(description="read", tooltip="Read the file at this path.", layout=widgets.Layout(width="70px"))
        self.unit = widgets.Dropdown(
            options=["auto", *UNITS],
            value="auto",
            description="unit",
            style=WIDE,
            tooltip="The file's length unit: auto finds it from the body's size.",
        )
        self.up = widgets.Dropdown(
            options=["auto", *UP_AXES],
            value="auto",
            description="up axis",
            style=WIDE,
            tooltip="The file's up axis: auto finds it from the poses (the head above the feet).",
        )
        self.summary = Line(
            (
                "Training needs PyTorch, which is not installed here (see beside Train); you can still read your "
                "dancer's file and check what the workbench finds in it. "
            )
            * bool(self.missing)
            + "Upload a BVH file of your dancer, or give its path: the workbench finds its joints' roles, "
            "its unit and its up axis, then trains a model on it."
        )
        self.still = Line()
        self.table = widgets.VBox()
        self.upload.observe(self._on_upload, "value")
        self.read.on_click(lambda _: self.load(self.file.value.strip()))
        for choice in (self.unit, self.up):
            choice.observe(self._on_shape, "value")
        return [
            self.upload,
            widgets.HBox([self.file, self.read]),
            widgets.HBox([self.unit, self.up]),
            self.summary,
            self.status,
            widgets.HBox([self.still, self.table], layout=widgets.Layout(flex_flow="row wrap")),
        ]

    def _on_upload(self, change) -> None:
        if not change["new"]:
            return
        upload = change["new"][0]
        name, content = Path(upload["name"]).name, bytes(upload["content"])
        self.upload.value = ()  # the same file can be uploaded again after a change
        if Path(name).suffix.lower() != ".bvh" or not content.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"HIERARCHY"):
            self.status.failed(
                f"{name} is not a BVH file (a BVH file begins with HIERARCHY): export your motion "
                f"capture as BVH and upload that. Nothing was changed."
            )
            return
        path = self.folder / "uploads" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
        if self.load(path):  # the button says which file it took (its count goes with the value emptied above)
            self.upload.description = f"upload a BVH · {name if len(name) <= 28 else name[:25] + '…'}"

    def load(self, path, roles: dict | None = None) -> bool:
        """Read ``path`` with the unit, up axis and ``roles`` chosen (default: none over the body's); show
        it. A file that cannot be used is said, and what was read before is kept. Whether it was read."""
        if not str(path):
            self.status.failed("Give the path of a BVH file first.")
            return False
        roles = dict(roles or {})
        try:
            motion = load_motion(path, unit=self.unit.value, up=self.up.value, roles=roles or None)
        except WorkbenchError as exc:
            kept = f" {self.path.name} is still the one read." if self.path is not None else ""
            self.status.failed(f"{exc}.{kept}")
            return False
        self.path, self.motion, self.roles = Path(path), motion, roles
        self.status.clear()
        self._show_motion()
        return True

    def set_role(self, role: str, joint: str) -> bool:
        """Give ``role`` to the skeleton's point ``joint`` and read the file again with it."""
        if self.motion is None:
            return False
        read = self.load(self.path, {**self.roles, role: joint})
        if not read:
            self._show_motion()  # the table as the file was read
        return read

    def _on_shape(self, change) -> None:
        if self.echo or self.path is None:
            return
        if not self.load(self.path, self.roles):  # back to what the file was read with
            with self.echo:
                change["owner"].value = change["old"]

    def _show_motion(self) -> None:
        m = self.motion
        height = body_height(m.skeleton)
        tall = f" · height <b>{height:.0f} cm</b>" if height else ""
        self.summary.value = (
            f"<b>{html.escape(self.path.name)}</b>: {m.skeleton.n_joints} joints, {m.n_frames} frames at "
            f"{m.fps:g} fps ({m.source_fps:.4g} in the file), {m.duration:.1f} s · unit <b>{m.unit}</b>, "
            f"up <b>{m.up}</b> (turned to +Y){tall}"
        )
        self.still.value = skeleton_svg(m)
        names = list(m.skeleton.names)
        rows = []
        for role in ROLES:
            if role not in m.roles.joints:
                continue
            choice = widgets.Dropdown(
                options=names,
                value=m.roles.joints[role],
                layout=widgets.Layout(width="170px"),
                tooltip=f"The joint that plays the {role.replace('_', ' ')}: choose another if it is wrong.",
            )
            choice.observe(lambda change, role=role: self.set_role(role, change["new"]), "value")
            rows.append(
                widgets.HBox(
                    [
                        widgets.Label(role.replace("_", " "), layout=widgets.Layout(width="100px")),
                        choice,
                        widgets.Label(m.roles.how[role]),
                    ]
                )
            )
        self.table.children = rows
        self.train_button.disabled = bool(self.missing) or (self.run is not None and self.run.state == "running")


class OwnDancerPanel(_FileReader, widgets.VBox):
    """Upload or path, unit and up axis, the file's summary and still, the role table; the training
    length, Train and Cancel, the progress and its curves; the result in words and Play.

    ``play(model, motion)`` is what Play calls (`Workbench.play`); ``folder`` is where uploads and
    models go (default: a temporary folder the panel removes on `close`). ``motion`` is the recording
    read, ``trained`` the ``(model, motion)`` last trained, ``run`` the `TrainingProcess` last started.
    """

    def __init__(self, play=None, folder=None, **kwargs):
        self._play = play
        self._temp = None if folder else tempfile.TemporaryDirectory(prefix="workbench-own-dancer-")
        self.folder = Path(folder or self._temp.name)
        self.kernel = KernelThread()
        self._lock = threading.Lock()  # the poller and the buttons (without a kernel the poller has a thread)
        self.path = self.motion = self.run = self.trained = self._poller = None
        self.roles: dict[str, str] = {}  # the roles chosen in the table, over what the body says
        self._runs, self._key, self.echo = 0, None, Echo()
        try:  # what training needs and this install lacks, said before the upload and beside Train
            require_torch("Training", load=False)
            self.missing = ""
        except NotInstalledError as exc:
            self.missing = str(exc)
        self.status = Status()
        self.status.add_class("workbench-own-status")
        super().__init__([*self._reader_rows(), *self._training_rows()], **kwargs)

    def _training_rows(self) -> list:
        """The training's widgets (its length, Train and Cancel, the progress, the result, Play), made and
        wired; the rows they take in the panel."""
        self.length = widgets.ToggleButtons(
            options=LENGTHS,
            value="full",
            description="training",
            style=WIDE,
            tooltip="How long to train: until the model has learned the recording, or a quick try.",
            tooltips=[
                "Train until the validation error stops improving: about 7 minutes for five minutes of motion, less for less.",
                "A few epochs, to see the whole path in a minute: the dancer will move only roughly like the recording.",
            ],
        )
        self.train_button = widgets.Button(
            description="Train",
            icon="play",
            disabled=True,
            tooltip=f"Train a model on this recording, in a process of its own {lowered_priority()[1]}: the dancer goes on.",
        )
        self.train_button.add_class("workbench-own-train")
        self.cancel_button = widgets.Button(
            description="Cancel",
            icon="stop",
            disabled=True,
            tooltip="Stop training; the last checkpoint is kept and Train resumes from it.",
        )
        command = self.missing.split(": ", 1)[-1]
        self.needs = Status(
            f"<span style='color:{RED}'>Train needs PyTorch, not installed here:</span> <code>{html.escape(command)}</code>, "
            "then restart the workbench."
            if self.missing
            else ""
        )
        self.needs.add_class("workbench-own-needs")
        self.progress = Line()
        self.progress.add_class("workbench-own-progress")
        self.curves = Line()
        self.result = Line()
        self.play_button = widgets.Button(
            description="▶ Play",
            button_style="success",
            layout=widgets.Layout(display="none"),
            tooltip="Put the new model and its recording into the workbench.",
        )
        self.play_button.add_class("workbench-own-play")
        self.train_button.on_click(lambda _: self.train())
        self.cancel_button.on_click(lambda _: self.cancel())
        self.play_button.on_click(lambda _: self.play())
        return [
            self.length,
            widgets.HBox(
                [self.train_button, self.cancel_button, self.needs],
                layout=widgets.Layout(flex_flow="row wrap", align_items="center"),
            ),
            self.progress,
            self.curves,
            self.result,
            self.play_button,
        ]

    # ---- training ----
    def train(self) -> None:
        """Start training on the file read (resuming a cancelled or failed run of the same settings)."""
        with self._lock:
            if self.missing:  # said beside the button, which is off: from code too
                self.needs.failed(self.missing)
                return
            if self.motion is None or (self.run is not None and self.run.state == "running"):
                return
            key = (str(self.path), self.unit.value, self.up.value, tuple(sorted(self.roles.items())), self.length.value)
            runs = self._runs
            resume = (
                key == self._key
                and self.run is not None
                and self.run.state in ("cancelled", "failed")
                and (self.folder / f"model{runs}" / CHECKPOINT_NAME).is_file()
            )
            if not resume:
                runs += 1
            try:
                run = TrainingProcess(
                    self.path,
                    self.folder / f"model{runs}",
                    self.roles,
                    self.unit.value,
                    self.up.value,
                    QUICK_EPOCHS if self.length.value == "quick" else None,
                    resume,
                    measure_alignment=self.length.value != "quick",
                )
            except NotInstalledError as exc:  # said beside the button pressed
                self.needs.failed(str(exc))
                return
            self._runs, self._key = runs, key
            self._training, self.run = self.motion, run
            self.train_button.disabled, self.cancel_button.disabled = True, False
            self.result.value = ""
            self.status.clear()
            self.progress.value = f"{'Resuming' if resume else 'Starting'} the training on {html.escape(self.path.name)}…"
            self._poller = self.kernel.every(0.5, self.refresh)

    def refresh(self) -> None:
        """Show the training's progress; when it has ended, its result (on the kernel's event loop)."""
        with self._lock:
            run = self.run
            if run is None or self._poller is None:
                return
            state = run.poll()
            self._show_progress()
            if state != "running":
                self._ended()

    def wait(self, timeout: float | None = None) -> str:
        """Block until the training ends (a notebook cell, a test), then show it; the run's state."""
        self.run.wait(timeout)
        self.refresh()
        return self.run.state

    def cancel(self) -> None:
        """Stop the training; its last checkpoint stays, and Train resumes from it."""
        with self._lock:
            if self.run is None or self.run.state != "running":
                return
            self.run.cancel()
            self._show_progress()
            self._ended()

    def _show_progress(self) -> None:
        run, name = self.run, html.escape(Path(self.run.motion).name)
        if run.plan is None:
            return
        left = run.seconds_left()
        soon = f", {duration_in_words(left)} left at most" if left is not None and run.state == "running" else ""
        self.progress.value = f"Training on {name}: epoch {run.epoch} of {run.plan['max_epochs']}{soon}."
        if run.history:
            self.curves.value = curves_svg(run.history, run.plan["max_epochs"])

    def _ended(self) -> None:
        """The run has ended: the model and Play, or what went wrong and how to go on."""
        self._poller.cancel()
        self._poller = None
        run, name = self.run, html.escape(Path(self.run.motion).name)
        self.train_button.disabled, self.cancel_button.disabled = bool(self.missing) or self.motion is None, True
        kept = (run.out / CHECKPOINT_NAME).is_file()
        again = (
            f" The checkpoint of epoch {run.epoch} is kept: Train resumes from it." if kept else " Press Train to start again."
        )
        if run.state == "cancelled":
            self.progress.value = f"Training on {name} cancelled at epoch {run.epoch}.{again}"
            return
        if run.state == "failed":
            failed = f"Training on {Path(run.motion).name} failed: {run.error}."
            self.status.failed(failed, again + " The dancer plays on as before.")
            return
        try:
            model = load_model(run.out)
        except WorkbenchError as exc:
            self.status.failed(f"The model trained on {Path(run.motion).name} cannot be read: {exc}")
            return
        self.trained = (model, self._training)
        self.progress.value = f"Trained on {name}: the model is in {html.escape(str(run.out))}."
        self.result.value = card_words(model.card)
        self.play_button.layout.display = "flex" if self._play is not None else "none"

    def play(self) -> bool:
        """Put the trained model and its recording into the workbench. Whether it did."""
        if self.trained is None or self._play is None:
            return False
        if self.status.run(self._play, *self.trained):
            self.result.value += f" <b>Playing it now</b> ({html.escape(self.trained[1].source)})."
            return True
        return False

    def close(self):
        self.cancel()
        if self._temp is not None:
            self._temp.cleanup()
        super().close()
