"""Callbacks that other parts register on the engine (or the instrument): called in order, each failure
reported and never passed on, so that one broken view cannot stop the show or the control that was set."""

from __future__ import annotations

import threading

from .problems import Problems, what

__all__ = ["Callbacks"]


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
