"""The engine's live clock: one frame every 20 ms on a thread of its own, fed by a stepper thread.

The stepper computes the next step while the last frame of the current one is still to go, so a slow
step (the machine busy elsewhere) has three frame slots before a frame leaves late, and the listeners
never wait for the model. A step that fails holds the last pose (`Engine.held`), so the view and the
sound go on; after a stall shorter than ``CATCH_UP_S`` the clock catches up (sound buffers downstream
stay whole), after a longer one it starts again from now.
"""

from __future__ import annotations

import gc
import threading
import time
from collections import deque

from .motion import FPS

__all__ = ["LiveClock"]


class LiveClock:
    """Start / stop / running for one engine's two live threads; `stop` joins them."""

    CATCH_UP_S = 0.5

    def __init__(self, engine):
        self.engine = engine
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self._ready: deque = deque()  # frames computed, not yet sent: (index, rotations, positions)
        self._fed = threading.Condition()

    @property
    def running(self) -> bool:
        return bool(self._threads) and all(t.is_alive() for t in self._threads)

    @property
    def stepper(self) -> threading.Thread | None:
        return self._threads[0] if self._threads else None

    def start(self) -> None:
        """Start both threads; returns at once. Everything loaded so far (the model, the libraries, the notebook's
        objects) is moved out of the garbage collector's sight (`gc.freeze`): a full collection over it
        takes about 0.2 s, long enough to make frames late and sound stutter, and none of it is garbage."""
        if self.running:
            return
        self.stop()
        gc.collect()
        gc.freeze()
        self._stop.clear()
        self._ready.clear()
        self._threads = [threading.Thread(target=self._run_stepper, name="workbench-stepper", daemon=True),
                         threading.Thread(target=self._run_clock, name="workbench-engine", daemon=True)]
        for thread in self._threads:
            thread.start()

    def stop(self) -> None:
        self._stop.set()
        with self._fed:
            self._fed.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads = []

    def _run_stepper(self) -> None:
        """Keep the queue fed: the next step as soon as no more than one frame is left in it."""
        engine, pose = self.engine, None  # the last frame computed: held if a step fails
        while not self._stop.is_set():
            with self._fed:
                while len(self._ready) > 1 and not self._stop.is_set():
                    self._fed.wait()
            if self._stop.is_set():
                return
            try:
                frames = engine.step()
                pose = frames.rotations[-1], frames.positions[-1]
            except Exception as exc:
                engine.problems.report("the dancer's step", exc)
                frames = engine.held(pose)
                self._stop.wait(len(frames) / FPS / 2)  # a step that keeps failing must not spin
            with self._fed:
                self._ready.extend((frames.first + k, frames.rotations[k], frames.positions[k]) for k in range(len(frames)))
                self._fed.notify_all()

    def _run_clock(self) -> None:
        engine, period = self.engine, 1.0 / FPS
        deadline = time.perf_counter()
        while not self._stop.is_set():
            with self._fed:
                while not self._ready and not self._stop.is_set():
                    self._fed.wait()
                if self._stop.is_set():
                    return
                index, rotations, positions = self._ready.popleft()
                self._fed.notify_all()
            if time.perf_counter() - deadline > period:  # this frame missed its 20 ms slot
                engine.late_frames += 1
            engine.listeners(index, rotations, positions)
            deadline += period
            late = time.perf_counter() - deadline
            if late > self.CATCH_UP_S:  # fell far behind (a long stall): start again from now
                deadline = time.perf_counter()
            else:
                self._stop.wait(max(0.0, -late))
