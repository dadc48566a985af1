"""The instrument live on the sound card (extra ``[audio]``: sounddevice, which needs the system's PortAudio).

The engine's clock drives the sound: every frame the engine emits (50 fps, on its thread) is played
into the instrument, and the 960 samples it yields are queued for a writer thread, which writes them
to the card (PortAudio's blocking ``write``). The card's own buffer is kept ``latency`` seconds full:
silence that long is written first, and again after the card ran dry. That buffer is outside this
process, so the card plays on from it while every thread of the process waits for a core, which on two
cores beside a browser and a training happened for up to 120 ms (models/README.md); a callback could
not do that, since it is a thread of the process too and must hand over a block whether the frames have
come or not. What the card cannot take at once waits in the queue (the frames the clock catches up with
after a stall), at most ``max_latency`` seconds; beyond that the oldest audio is dropped, so that the
sound never lags the dancer by more than that and the card's buffer.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np

from ..core.errors import AudioError

__all__ = ["AudioError", "LiveSound"]


class LiveSound:
    """Feeds an `Instrument` from an `Engine`'s live frames and plays it on the sound card.

    The default ``latency``, 100 ms, is what the sound waits in the card, as long as the page's picture
    waits before it plays the frames (`DancerView.delay_ms`), so that sound and a projected page stay in
    step, and longer than nearly every stall measured beside a browser and a training. ``underruns``
    counts the times the card ran dry (PortAudio's ``output_underflow``); each is heard, as is sound
    dropped (``dropped_samples``) after a stall longer than ``max_latency``.
    """

    def __init__(self, engine, instrument, block: int = 256, latency: float = 0.1, max_latency: float = 0.2, device=None):
        for name, seconds in (("latency", latency), ("max_latency", max_latency)):
            if not seconds > 0:
                raise AudioError(f"{name} ({seconds} s) must be more than 0")
        self.engine, self.instrument = engine, instrument
        self.block, self.latency, self.device = block, latency, device
        self.sample_rate = instrument.bank.config.sample_rate
        self._queue_max = int(max_latency * self.sample_rate)
        self._queue: deque[np.ndarray] = deque()
        self._queued = 0
        self._fed = threading.Condition()
        self.underruns = 0
        self.dropped_samples = 0
        self.peak = 0.0
        self.taps: list = []  # callbacks given every block of sound as it is made (a recorder)
        self._stream = None
        self._writer: threading.Thread | None = None
        self._stop = threading.Event()

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: one frame of the dancer → one frame of sound, queued for the card while it plays."""
        audio = self.instrument.render(positions[None])
        self.peak = max(self.peak, float(np.abs(audio).max()) if len(audio) else 0.0)
        for tap in list(self.taps):
            tap(audio)
        if self._writer is None:
            return
        with self._fed:
            self._queue.append(audio)
            self._queued += len(audio)
            while self._queued > self._queue_max and len(self._queue) > 1:
                old = self._queue.popleft()
                self._queued -= len(old)
                self.dropped_samples += len(old)
            self._fed.notify()

    def start(self, stream=None) -> None:
        """Open the sound card and start playing; the engine's live clock is started if it is not running.
        ``stream``: an output stream with PortAudio's blocking ``write`` to play on instead (a stand-in
        card; sounddevice's ``OutputStream`` is one)."""
        if self._writer is not None:
            return
        stream = self._open() if stream is None else stream
        try:
            stream.start()
        except Exception as exc:  # PortAudioError and friends: the device went away, or is busy
            raise AudioError(f"cannot start the sound output ({exc})") from None
        self._stream = stream
        self._stop.clear()
        self._writer = threading.Thread(target=self._write, name="workbench-sound", daemon=True)
        self._writer.start()
        self.engine.add_listener(self.on_frame)
        if not self.engine.running:
            self.engine.start()

    def _open(self):
        try:
            import sounddevice as sd
        except ImportError:
            raise AudioError("live sound needs the [audio] extra: pip install 'puppeteering-workbench[audio]'") from None
        except OSError as exc:  # the library is there but PortAudio is not
            raise AudioError(f"PortAudio is missing ({exc}); on Debian/Ubuntu: sudo apt-get install libportaudio2") from None
        try:
            return sd.OutputStream(samplerate=self.sample_rate, blocksize=self.block, channels=2, dtype="float32",
                                   latency=self.latency, device=self.device)
        except Exception as exc:  # PortAudioError and friends: no device, busy device, bad settings
            raise AudioError(f"cannot open the sound output ({exc})") from None

    def _write(self) -> None:
        """The writer thread: silence to fill the card's buffer, then each frame's sound as it comes."""
        stream, full = self._stream, int(self.latency * self.sample_rate)
        stream.write(np.zeros((full, 2), dtype=np.float32))
        while not self._stop.is_set():
            with self._fed:
                while not self._queue and not self._stop.is_set():
                    self._fed.wait()
                if self._stop.is_set():
                    return
                audio = self._queue.popleft()
                self._queued -= len(audio)
                waiting = self._queued
            if stream.write(audio.astype(np.float32)):  # the card ran dry before this: heard
                self.underruns += 1
                # fill its buffer again, less what is on its way, so that the next stall is not heard too
                # and the sound lags no more than before
                stream.write(np.zeros((max(0, full - len(audio) - waiting), 2), dtype=np.float32))

    def stop(self) -> None:
        """Stop playing (the engine keeps running)."""
        self.engine.remove_listener(self.on_frame)
        if self._writer is None:
            return
        self._stop.set()
        with self._fed:
            self._fed.notify_all()
        self._writer.join(timeout=2.0)
        self._writer = None
        with self._fed:
            self._queue.clear()
            self._queued = 0
        self._stream.stop()
        self._stream.close()
        self._stream = None
