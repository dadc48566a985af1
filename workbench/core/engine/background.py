"""The one life cycle of every background thread (the devices' readers, the OSC receiver, the recorder):
its work in ``_run`` on a thread of its own until stopped, ``start`` / ``stop`` / ``with``; and the
words for what a device adapter is doing."""

from __future__ import annotations

import threading
from enum import Enum

from ..errors import StillRunningError

__all__ = ["Background", "DeviceStatus"]


class DeviceStatus(str, Enum):
    """What a device adapter (the sensor, a MIDI input) is doing. Each compares equal to its words
    (``"connected"``), which the panels, the command line and OSC show."""

    STOPPED = "stopped"
    CONNECTING = "connecting"
    CONNECTED = "connected"
    NO_DATA = "no data"  # the port is open but silent (the sensor)
    BAD_DATA = "bad data"  # bytes that are not the protocol: garbage, a wrong baud rate, another chip (the sensor)
    DISCONNECTED = "disconnected"  # the port went away; the adapter connects again by itself

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class Background:
    """``start`` / ``stop`` / ``with`` around ``_run``, which loops until ``self._stop`` is set.

    ``_starting`` runs on the caller's thread before the thread starts (so a missing library is said at
    once, not on the thread), ``_stopped`` after it has ended.
    """

    thread_name = "workbench-device"
    #: how long `stop` waits for the thread (a device's read may block that long); None: until it ends
    join_timeout: float | None = 2.0
    #: how long a start waits for the thread of a stop whose join gave up
    STILL_RUNNING_S = 10.0

    def __init__(self):
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _run(self) -> None:
        raise NotImplementedError

    def _starting(self) -> None:
        pass

    def _stopped(self) -> None:
        pass

    def start(self):
        """Start the thread (nothing if it runs). Each start has a stop event of its own; a thread told to stop
        whose join gave up is waited on first (at most ``STILL_RUNNING_S``), so two never run at once."""
        self._starting()
        thread = self._thread
        if thread is not None and thread.is_alive():
            if not self._stop.is_set():
                return self
            thread.join(timeout=self.STILL_RUNNING_S)
            if thread.is_alive():
                raise StillRunningError(
                    f"{thread.name}, told to stop, has not ended after {self.STILL_RUNNING_S:.0f} s; start it again once it has"
                )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=self.thread_name, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop and join the thread (``join_timeout``); one that outlives the join is kept for `start` to wait on."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=self.join_timeout)
            if not self._thread.is_alive():
                self._thread = None
        self._stopped()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
