"""The engine's live clock: one frame every 20 ms on a thread of its own, fed by a stepper thread.

The stepper computes each step as late as it safely can: when the first frame it would make is due
within its lead, twice what its recent steps took (95th percentile) and a little more, within
``LEAD_S``. A control set now reaches the frames of the next step; the later that step is computed, the
sooner the dancer answers (a camera or a sensor steering it: docs/results.md). A gripping reach's moved
target reaches the next frame that leaves: the clock grips each frame again as it sends it
(`Frames.as_it_leaves`). A machine busy elsewhere makes the steps longer and the lead with them, up to
the stepper's old rule (one frame still to go). The listeners never wait for the model. A step that
fails holds the last pose (`Engine.held`), so the view and the sound go on; after a stall shorter than
``CATCH_UP_S`` the clock catches up (sound buffers downstream stay whole), after a longer one it starts
again from now.
"""

from __future__ import annotations

import gc
import sys
import threading
import time
from collections import deque

import numpy as np

from ..errors import StillRunningError
from ..motion.motion import FPS

__all__ = ["LiveClock"]


class _Run:
    """One start's own state: its stop event, its queue of frames and the condition over both. A thread
    of an earlier start that outlived its stop (a step longer than the join) can only touch its own."""

    def __init__(self):
        self.stop = threading.Event()
        self.ready: deque = deque()  # frames computed, not yet sent: (a step's Frames, which of them)
        self.fed = threading.Condition()
        self.due = time.perf_counter()  # when the clock sends its next frame (the first of ready, or the next made)
        #: s from when each recent step should have begun (its lead before its first frame was due, or the last
        #: step's end if later) to its frames ready: the step and the stepper's waking late
        self.took: deque = deque(maxlen=100)

    def lead(self) -> float:
        """How long before its first frame is due a step begins: twice the 95th percentile of the last 100
        steps (8 s; the stepper's own waking included) and 5 ms, within `LiveClock.LEAD_S`; the most until 25
        steps are known. A percentile below the top leaves out the first steps' warming up."""
        least, most = LiveClock.LEAD_S
        if len(self.took) < 25:
            return most
        return min(most, max(least, 2 * float(np.percentile(self.took, 95)) + 0.005))

    def wake(self) -> None:
        with self.fed:
            self.fed.notify_all()


class LiveClock:
    """Start / stop / running for one engine's two live threads; `stop` joins them."""

    CATCH_UP_S = 0.5
    #: s: the least and the most a step begins before its first frame is due (the most: one frame still to go)
    LEAD_S = (0.010, 0.040)
    #: how long `start` waits for the threads of a stop whose join gave up (a step still under way)
    STILL_RUNNING_S = 10.0
    #: s: how often Python hands its lock from a thread that never waits to one that asks, while a clock runs.
    #: At Python's own 5 ms a busy thread beside the clock (a flood of landmarks, a long cell) kept it that long
    #: at each of a frame's turns, and the dancer fell to 11–50 frames/s, at 1 ms 39–50 (docs/results.md).
    SWITCH_S = 0.001
    _running = 0  # clocks running: meanwhile the loaded objects are out of the collector's sight (gc.freeze)
    _running_lock = threading.Lock()
    _switch_was = 0.005  # Python's switch interval before the first of them started

    def __init__(self, engine):
        self.engine = engine
        self._threads: list[threading.Thread] = []
        self._run: _Run | None = None

    @property
    def running(self) -> bool:
        return self._run is not None and not self._run.stop.is_set() and all(t.is_alive() for t in self._threads)

    def stepping_elsewhere(self) -> bool:
        """A thread of the clock's steps the engine (it runs, or a stopped one is still in its step), and the
        caller is not that thread: then an offline step would share the engine's state with it."""
        alive = [t for t in self._threads if t.is_alive()]
        return bool(alive) and threading.current_thread() not in alive

    def start(self) -> None:
        """Start both threads; returns at once. Everything loaded so far (the model, the libraries, the notebook's
        objects) is moved out of the garbage collector's sight (`gc.freeze`, until the last clock stops): a
        full collection over it takes about 0.2 s, long enough to make frames late and sound stutter. Until
        then too, Python switches threads every ``SWITCH_S`` at the most.

        A stop whose join gave up leaves its threads to end by themselves; a start waits for them (at most
        ``STILL_RUNNING_S``), so that two steppers never feed one dancer, and refuses if they live on."""
        if self.running:
            return
        self.stop()
        for thread in self._threads:
            thread.join(timeout=self.STILL_RUNNING_S)
            if thread.is_alive():
                raise StillRunningError(
                    f"the dancer's last step ({thread.name}) has not ended after "
                    f"{self.STILL_RUNNING_S:.0f} s; start it again once it has"
                )
        with LiveClock._running_lock:
            gc.collect()
            gc.freeze()
            if LiveClock._running == 0:
                LiveClock._switch_was = sys.getswitchinterval()
                sys.setswitchinterval(min(LiveClock._switch_was, self.SWITCH_S))
            LiveClock._running += 1
        run = self._run = _Run()
        self._threads = [
            threading.Thread(target=self._run_stepper, args=(run,), name="workbench-stepper", daemon=True),
            threading.Thread(target=self._run_clock, args=(run,), name="workbench-engine", daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    def stop(self) -> None:
        """Stop this start's threads and join them (2 s each); threads that outlive the join are kept, for
        `start` to wait on."""
        run = self._run
        if run is None or run.stop.is_set():
            return
        run.stop.set()
        run.wake()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads = [t for t in self._threads if t.is_alive()]
        with LiveClock._running_lock:
            LiveClock._running -= 1
            if LiveClock._running == 0:
                gc.unfreeze()  # engines let go of since (Workbench.play) can be collected again
                sys.setswitchinterval(LiveClock._switch_was)

    def _run_stepper(self, run: _Run) -> None:
        """Keep the queue fed: the next step when its first frame is due within the lead (`_Run.lead`)."""
        engine, pose, period = self.engine, None, 1.0 / FPS  # pose: the last frame computed, held if a step fails
        done = time.perf_counter()  # when the last step's frames were ready
        while not run.stop.is_set():
            lead = run.lead()  # it changes with each step only
            with run.fed:
                while not run.stop.is_set():
                    due = run.due + len(run.ready) * period  # when the clock would send this step's first frame
                    if due - time.perf_counter() <= lead:
                        break
                    run.fed.wait(due - lead - time.perf_counter())
            if run.stop.is_set():
                return
            try:
                frames = engine.step()
                pose = frames.rotations[-1], frames.positions[-1]
            except Exception as exc:
                engine.problems.report("the dancer's step", exc)
                frames = engine.held(pose)
                run.stop.wait(len(frames) / FPS / 2)  # a step that keeps failing must not spin
            with run.fed:
                began, done = max(due - lead, done), time.perf_counter()  # when it should have begun, at the earliest
                run.took.append(done - began)
                run.ready.extend((frames, k) for k in range(len(frames)))
                run.fed.notify_all()

    def _run_clock(self, run: _Run) -> None:
        engine, period = self.engine, 1.0 / FPS
        deadline = time.perf_counter()
        while not run.stop.is_set():
            with run.fed:
                while not run.ready and not run.stop.is_set():
                    run.fed.wait()
                if run.stop.is_set():
                    return
                frames, k = run.ready.popleft()
                run.due = deadline + period  # the next frame's turn
                run.fed.notify_all()
            if time.perf_counter() - deadline > period:  # this frame missed its 20 ms slot
                engine.late_frames += 1
            try:
                rotations, positions = frames.as_it_leaves(k, engine.controls)
            except Exception as exc:  # the step's own grip, then: the frame goes on time
                engine.problems.report("the dancer's grip", exc)
                rotations, positions = frames.rotations[k], frames.positions[k]
            engine.listeners(frames.first + k, rotations, positions)
            deadline += period
            late = time.perf_counter() - deadline
            if late > self.CATCH_UP_S:  # fell far behind (a long stall): start again from now
                with run.fed:
                    deadline = run.due = time.perf_counter()
            else:
                run.stop.wait(max(0.0, -late))
