"""The instrument live on the sound card (extra ``[audio]``: sounddevice, which needs the system's PortAudio).

The engine's clock drives the sound: every frame the engine emits (50 fps, on its thread) is played
into the instrument, and the 960 samples it yields go into a bounded buffer. The sound card's callback
(on PortAudio's thread) takes blocks from that buffer. It plays only once ``cushion`` seconds are
buffered, at the start and again after an underrun (a block it found too little for: silence for the
rest, counted), so that a stall of the clock's thread shorter than the cushion is not heard: with about
one frame buffered, one step slowed to 50 ms by a training and a browser beside it was heard as 12
underruns (models/README.md). When the buffer holds more than ``max_latency`` the oldest audio is
dropped, so sound never lags the dancer by more than that.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np

from ..core.errors import AudioError

__all__ = ["AudioError", "LiveSound"]


class LiveSound:
    """Feeds an `Instrument` from an `Engine`'s live frames and plays it on the sound card.

    The default ``cushion``, 100 ms, is latency the sound adds, as long as the page's picture waits before
    it plays the frames (`DancerView.delay_ms`), so that sound and a projected page stay in step; on two
    cores beside a browser and a training, the clock's thread stalled for up to 120 ms in three minutes
    (models/README.md). ``cushion=0`` plays as soon as there is sound.
    """

    def __init__(self, engine, instrument, block: int = 256, latency: str | float = "low", max_latency: float = 0.2,
                 cushion: float = 0.1, device=None):
        if not 0 <= cushion < max_latency:
            raise AudioError(f"the cushion ({cushion} s) must be at least 0 and less than max_latency ({max_latency} s)")
        self.engine, self.instrument = engine, instrument
        self.block, self.latency, self.device = block, latency, device
        self.sample_rate = instrument.bank.config.sample_rate
        self._max_samples = int(max_latency * self.sample_rate)
        self._cushion = int(cushion * self.sample_rate)
        self._playing = False  # the cushion was full and nothing ran short since
        self._buffer: deque[np.ndarray] = deque()
        self._buffered = 0
        self._lock = threading.Lock()
        self.underruns = 0
        self.dropped_samples = 0
        self.peak = 0.0
        self.taps: list = []  # callbacks given every block of sound as it is made (a recorder)
        self._stream = None

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: one frame of the dancer → one frame of sound into the buffer."""
        audio = self.instrument.render(positions[None])
        for tap in list(self.taps):
            tap(audio)
        with self._lock:
            self._buffer.append(audio)
            self._buffered += len(audio)
            while self._buffered > self._max_samples and len(self._buffer) > 1:
                old = self._buffer.popleft()
                self._buffered -= len(old)
                self.dropped_samples += len(old)

    def fill(self, out: np.ndarray) -> None:
        """Fill ``out (frames, 2)`` from the buffer (the sound card callback's work); silence while the
        cushion fills and on underrun."""
        need, k = len(out), 0
        with self._lock:
            self._playing = self._playing or self._buffered >= self._cushion
            while self._playing and k < need and self._buffer:
                chunk = self._buffer[0]
                take = min(need - k, len(chunk))
                out[k : k + take] = chunk[:take]
                k += take
                if take == len(chunk):
                    self._buffer.popleft()
                else:
                    self._buffer[0] = chunk[take:]
                self._buffered -= take
            if k < need:
                out[k:] = 0.0
                if self._playing:  # ran short while playing: heard (waiting for the cushion is not)
                    self.underruns += 1
                self._playing = False
        self.peak = max(self.peak, float(np.abs(out).max()) if need else 0.0)

    def start(self) -> None:
        """Open the sound card and start playing; the engine's live clock is started if it is not running."""
        try:
            import sounddevice as sd
        except ImportError:
            raise AudioError("live sound needs the [audio] extra: pip install 'puppeteering-workbench[audio]'") from None
        except OSError as exc:  # the library is there but PortAudio is not
            raise AudioError(f"PortAudio is missing ({exc}); on Debian/Ubuntu: sudo apt-get install libportaudio2") from None

        def callback(outdata, frames, time, status):
            self.fill(outdata)

        try:
            self._stream = sd.OutputStream(samplerate=self.sample_rate, blocksize=self.block, channels=2,
                                           dtype="float32", latency=self.latency, device=self.device, callback=callback)
            self._stream.start()
        except Exception as exc:  # PortAudioError and friends: no device, busy device, bad settings
            self._stream = None
            raise AudioError(f"cannot open the sound output ({exc})") from None
        self.engine.add_listener(self.on_frame)
        if not self.engine.running:
            self.engine.start()

    def stop(self) -> None:
        """Stop playing (the engine keeps running)."""
        self.engine.remove_listener(self.on_frame)
        if self._stream is not None:
            self._stream.stop()
            self._stream.close()
            self._stream = None
