"""A serial device's end of a pseudo-terminal, behind a path that stays the same when it is replugged.

The sensor simulator and the tests' MIDI controller stand in for hardware on a serial line with it:
the client opens ``path`` with pyserial as it would ``/dev/ttyUSB0``; `unplug` makes the device vanish
(the pty closes, the name goes away) and `plug` brings it back under the same name, as a udev symlink
does for a real device.
"""

from __future__ import annotations

import os
import select
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["PtyPort"]


class PtyPort:
    """The device side of a pty whose client side is reached through ``path``."""

    def __init__(self, name: str = "tty"):
        self._dir = Path(tempfile.mkdtemp(prefix=f"{name}-"))
        self.path = str(self._dir / name)
        self._lock = threading.Lock()
        self._fds: tuple[int, int] | None = None

    @property
    def plugged(self) -> bool:
        return self._fds is not None

    def plug(self) -> None:
        """Open a new pty behind ``path``."""
        import tty  # POSIX only, as pseudo-terminals are (`bno055_sim.AVAILABLE`)

        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line editing: bytes as they are (pyserial sets this too on open)
        with self._lock:
            previous, self._fds = self._fds, (master, slave)
        link = Path(self.path)
        link.unlink(missing_ok=True)
        link.symlink_to(os.ttyname(slave))
        self._close(previous)

    def unplug(self) -> None:
        """The device vanishes: the pty closes and ``path`` goes away."""
        with self._lock:
            fds, self._fds = self._fds, None
        Path(self.path).unlink(missing_ok=True)
        self._close(fds)

    def remove(self) -> None:
        """Unplugged for good, its folder removed."""
        self.unplug()
        self._dir.rmdir()

    @staticmethod
    def _close(fds) -> None:
        for fd in fds or ():
            os.close(fd)

    def write(self, data: bytes) -> bool:
        """Send ``data`` to the client; False when unplugged (the bytes are lost, as on a real cable)."""
        with self._lock:
            if self._fds is None:
                return False
            try:
                os.write(self._fds[0], data)
                return True
            except OSError:
                return False

    def read(self, timeout: float) -> bytes:
        """What the client wrote, waiting at most ``timeout`` s; b"" when nothing came or unplugged."""
        fds = self._fds
        if fds is None:
            time.sleep(timeout)
            return b""
        try:
            ready, _, _ = select.select([fds[0]], [], [], timeout)
            return os.read(fds[0], 256) if ready else b""
        except OSError:  # closed under us by unplug()
            return b""
