"""The instrument live on the sound card (extra ``[audio]``: sounddevice, which needs the system's PortAudio).

The engine's clock drives the sound: every frame the engine emits (50 fps, on its thread) is played into
the instrument, and the 960 samples it yields go to the card at once, on the same thread, with
PortAudio's blocking ``write`` given no more than the card has room for (``write_available``), so that
it never waits. The card's own buffer is kept ``latency`` seconds full: silence that long is written
first, and again after the card ran dry. That buffer is outside this process, so the card plays on from
it while every thread of the process waits for a core, which on two cores beside a browser and a
training happened for up to 120 ms (models/README.md). A callback could not do that, since it is a
thread of the process too and must hand over a block whether the frames have come or not. Nor does the
sound need a thread of its own: a writer thread between the clock and the card ran it dry no less often
(models/README.md), and a card that fails is now reported as any listener is (`Engine.problems`), where
that thread died unseen. What the card has no room for yet waits in a queue for the next frame (the rest
of a frame, or all of them while a card does not play), at most ``max_latency`` seconds; beyond that the
oldest audio is dropped, so that the sound never lags the dancer by more than that and the card's
buffer.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np

from ..core.errors import AudioError

__all__ = ["AudioError", "LiveSound"]


class LiveSound:
    """Feeds an `Instrument` from an `Engine`'s live frames and plays it on the sound card.

    The default ``latency``, 100 ms, is what the sound waits in the card, about as long as a frame takes
    from the engine's clock to the page's picture (the way there, then its wait in the page's jitter buffer,
    `DancerView.delay_ms`: about 55 ms in all, 80 beside the camera, docs/results.md), so that sound and a
    projected page stay in step, and longer than nearly every stall measured beside a browser and a training.
    Each frame fills the card up to that; the rest of it waits for the next. ``underruns`` counts the times
    the card ran dry (PortAudio's ``output_underflow``); each is heard, as is sound dropped
    (``dropped_samples``) that waited longer than ``max_latency`` for room in the card.
    """

    what = "the sound card"  # where its failures are reported (`Engine.problems`)

    def __init__(self, engine, instrument, block: int = 256, latency: float = 0.1, max_latency: float = 0.2, device=None):
        for name, seconds in (("latency", latency), ("max_latency", max_latency)):
            if not seconds > 0:
                raise AudioError(f"{name} ({seconds} s) must be more than 0")
        self.engine, self.instrument = engine, instrument
        self.block, self.latency, self.device = block, latency, device
        self.sample_rate = instrument.bank.config.sample_rate
        self._full = int(latency * self.sample_rate)
        self._queue_max = int(max_latency * self.sample_rate)
        self._queue: deque[np.ndarray] = deque()  # what the card had no room for yet, oldest first
        self._queued = 0
        self._lock = threading.Lock()  # the stream and the queue: the clock's thread writes, `stop` closes
        self.underruns = 0
        self.dropped_samples = 0
        self.peak = 0.0
        self.taps: list = []  # callbacks given every block of sound as it is made (a recorder)
        self._stream = None

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: one frame of the dancer → one frame of sound, written to the card while it plays."""
        audio = self.instrument.render(positions[None])
        self.peak = max(self.peak, float(np.abs(audio).max()) if len(audio) else 0.0)
        for tap in list(self.taps):
            tap(audio)
        with self._lock:
            if self._stream is None:
                return
            self._queue.append(audio.astype(np.float32))
            self._queued += len(audio)
            while self._queued > self._queue_max and len(self._queue) > 1:
                old = self._queue.popleft()
                self._queued -= len(old)
                self.dropped_samples += len(old)
            self._write(self._stream)

    def _write(self, stream) -> None:
        """What is queued, as far as the card has room for it."""
        room = stream.write_available
        while self._queue and room > 0:
            audio = self._queue.popleft()
            if len(audio) > room:  # the rest waits for the next frame
                audio, rest = audio[:room], audio[room:]
                self._queue.appendleft(rest)
            self._queued -= len(audio)
            room -= len(audio)
            if stream.write(audio):  # the card ran dry before this: heard
                self.underruns += 1
                # fill its buffer again, less what is on its way, so that the next stall is not heard too
                # and the sound lags no more than before
                silence = min(room, max(0, self._full - len(audio) - self._queued))
                stream.write(np.zeros((silence, 2), dtype=np.float32))
                room -= silence

    def start(self, stream=None) -> None:
        """Open the sound card and start playing; the engine's live clock is started if it is not running.
        ``stream``: an output stream with PortAudio's blocking ``write`` and ``write_available`` to play on
        instead (a stand-in card; sounddevice's ``OutputStream`` is one)."""
        if self._stream is not None:
            return
        stream = self._open() if stream is None else stream
        clock_started = not self.engine.running
        if clock_started:  # before the card's buffer is filled: the next frame comes within 20 ms of it
            self.engine.start()
        try:
            stream.start()
            stream.write(np.zeros((min(self._full, stream.write_available), 2), dtype=np.float32))
        except Exception as exc:  # PortAudioError and friends: the device went away, or is busy
            if clock_started:
                self.engine.stop()
            raise AudioError(f"cannot start the sound output ({exc})") from None
        with self._lock:
            self._stream = stream
        self.engine.add_listener(self.on_frame)

    def _open(self):
        try:
            import sounddevice as sd
        except ImportError:
            raise AudioError("live sound needs the [audio] extra: pip install 'puppeteering-workbench[audio]'") from None
        except OSError as exc:  # the library is there but PortAudio is not
            raise AudioError(f"PortAudio is missing ({exc}); on Debian/Ubuntu: sudo apt-get install libportaudio2") from None
        try:
            return sd.OutputStream(
                samplerate=self.sample_rate,
                blocksize=self.block,
                channels=2,
                dtype="float32",
                latency=self.latency,
                device=self.device,
            )
        except Exception as exc:  # PortAudioError and friends: no device, busy device, bad settings
            raise AudioError(f"cannot open the sound output ({exc})") from None

    def stop(self) -> None:
        """Stop playing (the engine keeps running)."""
        self.engine.remove_listener(self.on_frame)
        with self._lock:  # a frame being written on the clock's thread finishes first
            stream, self._stream = self._stream, None
            self._queue.clear()
            self._queued = 0
        if stream is not None:
            stream.stop()
            stream.close()
