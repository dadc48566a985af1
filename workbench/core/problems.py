"""Failures that must not stop the show: a broken view, sound or recorder is reported, never fatal.

The engine's clock and stepper call listeners that belong to other parts (the view, the sound, a
recorder). When one raises, the dancer goes on; the failure is logged once (not 50 times a second),
counted, and kept as the latest `Problem` of its place, so that a page can say what went wrong and
when it stopped going wrong. `Callbacks` is how those listeners are held: each one's failure
becomes a problem here instead of reaching the caller.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, replace

__all__ = ["Callbacks", "Problem", "Problems", "what"]

log = logging.getLogger("workbench")


@dataclass(frozen=True)
class Problem:
    """The latest failure in one place: ``where`` in plain words, ``message``, when first and last seen
    (``time.monotonic``), and how often."""

    where: str
    message: str
    first: float
    last: float
    count: int


def what(callback) -> str:
    """A listener's place in plain words: its owner's ``what`` attribute, else the callback's name."""
    owner = getattr(callback, "__self__", None)
    return getattr(owner, "what", None) or getattr(callback, "__qualname__", repr(callback))


class Problems:
    """The latest problem of each place; ``report`` is safe from any thread."""

    def __init__(self):
        self._lock = threading.Lock()
        self._latest: dict[str, Problem] = {}

    def report(self, where: str, exc: BaseException) -> Problem:
        message = f"{type(exc).__name__}: {exc}"
        now = time.monotonic()
        with self._lock:
            old = self._latest.get(where)
            if old is not None and old.message == message:
                problem = replace(old, last=now, count=old.count + 1)
            else:
                problem = Problem(where, message, now, now, 1)
            self._latest = {**self._latest, where: problem}
        if problem.count == 1:  # once per distinct failure, with its traceback
            log.error("%s failed (the dancer goes on): %s", where, message, exc_info=exc)
        return problem

    def latest(self) -> list[Problem]:
        """Every place's latest problem, the most recent first."""
        return sorted(self._latest.values(), key=lambda p: -p.last)

    def recent(self, seconds: float) -> list[Problem]:
        """Problems seen within the last ``seconds``: those still going on."""
        now = time.monotonic()
        return [p for p in self.latest() if now - p.last <= seconds]


class Callbacks:
    """An ordered set of callbacks; ``add`` and ``remove`` swap the whole tuple under a lock, so a call made
    on another thread at the same moment sees the old set or the new one, never half of it."""

    def __init__(self, problems: Problems):
        self.problems = problems
        self._lock = threading.Lock()
        self._callbacks: tuple = ()

    def add(self, callback) -> None:
        with self._lock:
            self._callbacks = self._callbacks + (callback,)

    def remove(self, callback) -> None:
        with self._lock:
            self._callbacks = tuple(c for c in self._callbacks if c != callback)

    def __contains__(self, callback) -> bool:
        return callback in self._callbacks

    def __len__(self) -> int:
        return len(self._callbacks)

    def __call__(self, *args) -> None:
        for callback in self._callbacks:
            try:
                callback(*args)
            except Exception as exc:
                self.problems.report(what(callback), exc)
