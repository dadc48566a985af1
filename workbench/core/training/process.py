"""Training in a process of its own: `puppeteer train` at a lower priority with one torch thread,
followed through its ``--progress`` file.

Training in the kernel's process would compete with the live dancer for the GIL and the cores; in a
process of its own, in the idle class, it takes only what the live clock, the sound and the browser
leave (benchmarks/soak.py --beside-training measures it; the figures are in models/README.md). Its checkpoint is written every epoch, aside then renamed, so
that a process stopped at any moment leaves one to resume from.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

from ..errors import require_torch

__all__ = ["TrainingProcess"]

#: how much lower than the kernel the training runs (os.nice): the live clock comes first
NICENESS = 19


def _lower_priority() -> None:  # in the child, in a session of its own, before it runs python
    """The lowest priority there is: on Linux the idle class, which runs only on a core nothing else wants,
    so that the live clock, the sound and the browser are never kept waiting by the training; on macOS
    nice 19 and, from Python 3.12, the background band (its CPU and disk come last).

    Where the kernel groups each session's processes (autogroup, on by default in most distributions), the
    idle class ranks a process only within its group; a training in the kernel's group would spend that
    group's share of the cores, and the live clock would wait on the browser's group for it. So the
    training runs in a session of its own, and its group too is set to the lowest priority."""
    os.nice(NICENESS)
    if hasattr(os, "sched_setscheduler"):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    if hasattr(os, "PRIO_DARWIN_BG"):
        os.setpriority(os.PRIO_DARWIN_PROCESS, 0, os.PRIO_DARWIN_BG)
    try:
        Path("/proc/self/autogroup").write_text(f"{NICENESS}\n")
    except OSError:  # no autogroups here (another system, or a kernel without them)
        pass


def lowered_priority() -> tuple[dict, str]:
    """How this system starts the training below the live dancer: `subprocess.Popen`'s options for it,
    and the words for it (which the panel shows)."""
    if os.name == "nt":  # Windows: the idle priority class, the nearest it has to Linux's idle class (subprocess's values)
        flags = getattr(subprocess, "IDLE_PRIORITY_CLASS", 0x40) | getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0x200)
        return dict(creationflags=flags), "in Windows' idle priority class"
    words = (
        "in the idle scheduling class"
        if hasattr(os, "sched_setscheduler")
        else "at nice 19 in the background band"
        if hasattr(os, "PRIO_DARWIN_BG")
        else f"at nice {NICENESS}"
    )
    return dict(start_new_session=True, preexec_fn=_lower_priority), words


class TrainingProcess:
    """One ``puppeteer train`` run of one motion file into ``out``; `poll` follows it, `cancel` stops it.
    ``epochs`` and ``measure_alignment`` are `TrainConfig`'s (None: sized by the data).

    ``state`` is ``"running"``, ``"done"`` (the model is in ``out``), ``"failed"`` (``error`` says why:
    the last line the process wrote on stderr, or the signal that stopped it) or ``"cancelled"``.
    ``plan`` is the training's plan (``max_epochs``, ``epoch`` it started from, ``estimated_s``) once it
    has one; ``history`` its epochs so far (losses, ``val_position_cm``, ``wall_s``), earlier runs'
    included when it resumed. `poll` and `cancel` may be called from different threads.

    Examples
    --------
    >>> run = TrainingProcess("my_dance.bvh", "models/mine", epochs=5)  # doctest: +SKIP
    >>> run.wait().state  # doctest: +SKIP
    'done'
    """

    def __init__(
        self,
        motion,
        out,
        roles: dict | None = None,
        unit: str = "auto",
        up: str = "auto",
        epochs: int | None = None,
        resume: bool = False,
        measure_alignment: bool = True,
    ):
        require_torch("Training", load=False)
        self.motion, self.out = str(motion), Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.progress_path, self.log_path = self.out / "progress.jsonl", self.out / "train.log"
        command = [
            sys.executable,
            "-m",
            "workbench.cli",
            "train",
            self.motion,
            "--out",
            str(self.out),
            "--progress",
            str(self.progress_path),
            "--threads",
            "1",
            "--checkpoint-every",
            "1",
            "--unit",
            unit,
            "--up",
            up,
        ]
        if roles:
            (self.out / "roles.json").write_text(json.dumps(roles, indent=1) + "\n")
            command += ["--roles", str(self.out / "roles.json")]
        if epochs is not None:
            command += ["--epochs", str(epochs)]
        if resume:
            command.append("--resume")
        if not measure_alignment:  # the model plays unaligned (a quick try: the measure would outlast its epochs)
            command.append("--no-measure-alignment")
        self.progress_path.unlink(missing_ok=True)  # a resumed run's plan carries the history so far
        self.state, self.error, self.plan, self.history = "running", "", None, []
        self._lock, self._offset = threading.Lock(), 0
        env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        with open(self.log_path, "w") as log:
            self.process = subprocess.Popen(
                command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, **lowered_priority()[0]
            )

    @property
    def epoch(self) -> int:
        """The last epoch finished (its checkpoint is written before its progress line)."""
        return self.history[-1]["epoch"] if self.history else (self.plan or {}).get("epoch", 0)

    def seconds_left(self) -> float | None:
        """The time the remaining epochs will take at the pace so far, and the measure after them (the plan's
        estimate before the first)."""
        if self.plan is None:
            return None
        left = self.plan["max_epochs"] - self.epoch
        new = [row for row in self.history if row["epoch"] > self.plan["epoch"]]
        if not new:
            return self.plan["estimated_s"]
        return left * new[-1]["wall_s"] / new[-1]["epoch"] + self.plan.get("after_s", 0.0)

    def poll(self) -> str:
        """Read what the process wrote since the last call and whether it has ended; returns ``state``."""
        with self._lock:
            if self.state == "running":
                ended = self.process.poll()
                self._read()
                if ended is not None:
                    self.state = "done" if ended == 0 else "failed"
                    self.error = "" if ended == 0 else self._why(ended)
            return self.state

    def wait(self, timeout: float | None = None) -> "TrainingProcess":
        """Block until the process ends (or ``timeout`` seconds pass); itself, polled."""
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        self.poll()
        return self

    def cancel(self) -> None:
        """Stop the process; the checkpoint it last wrote stays in ``out`` for a resumed run."""
        with self._lock:
            if self.state != "running":
                return
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            self._read()
            self.state = "cancelled"

    def _read(self) -> None:
        try:
            with open(self.progress_path, "rb") as f:
                f.seek(self._offset)
                data = f.read()
        except FileNotFoundError:
            return
        lines = data.split(b"\n")
        self._offset += len(data) - len(lines[-1])  # a line still being written is read next time
        for line in lines[:-1]:
            row = json.loads(line)
            if "plan" in row:
                self.plan, self.history = row["plan"], list(row["plan"]["history"])
            else:
                self.history.append(row["epoch"])

    def _why(self, code: int) -> str:
        """The process's last words: the last line of its output (its error), or the signal that ended it."""
        if code < 0:
            return f"the training process was stopped by {signal.Signals(-code).name} (out of memory, or killed)"
        lines = [
            part.strip()
            for line in self.log_path.read_text(errors="replace").splitlines()
            for part in line.split("\r")
            if part.strip()
        ]
        return lines[-1].removeprefix("puppeteer train: ") if lines else f"the training process ended with code {code}"
