"""The instrument heard in the browser: live, gapless, from the engine's clock; or a rendered file.

Every frame the engine emits is played into the instrument (960 samples at 48 kHz); every ``chunk_frames``
frames the samples go to the browser as one binary message with a sequence number, as int16 PCM. The
page's AudioWorklet plays them from a bounded jitter buffer (``js/audio.js``). The instrument is only
rendered while at least one page has pressed Start. For the stage, prefer the sound card
(`workbench.devices.audio.LiveSound`): no browser, no network, lower latency.
"""

from __future__ import annotations

import io

import anywidget
import ipywidgets as widgets
import numpy as np
import traitlets

from ..core.instrument import pcm16, save_wav
from .common import bundle

__all__ = ["BrowserSound", "rendered_audio"]


class BrowserSound(anywidget.AnyWidget):
    """A Start/Stop button and a status line; plays ``instrument`` as ``engine`` dances."""

    what = "the sound"

    _esm = bundle("audio.js")
    sample_rate = traitlets.Int(48_000).tag(sync=True)
    prebuffer = traitlets.Float(0.2).tag(sync=True)  # s queued before playing starts (and after an underrun)
    max_buffer = traitlets.Float(0.5).tag(sync=True)  # s: more is dropped, oldest first
    listeners = traitlets.Int(0).tag(sync=True)  # pages playing now

    def __init__(self, engine, instrument, chunk_frames: int = 4, **kwargs):
        super().__init__(sample_rate=instrument.bank.config.sample_rate, **kwargs)
        self.engine, self.instrument, self.chunk_frames = engine, instrument, chunk_frames
        self._pending: list[np.ndarray] = []
        self.sequence = 0
        self.peak = 0.0
        engine.add_listener(self.on_frame)

    def follow(self, engine, instrument) -> None:
        """Sound ``instrument`` as ``engine`` dances from now on, in place of the pair it played."""
        self.engine.remove_listener(self.on_frame)
        self.engine, self.instrument = engine, instrument
        self._pending = []
        self.sample_rate = instrument.bank.config.sample_rate
        engine.add_listener(self.on_frame)

    def on_frame(self, index, rotations, positions) -> None:
        """Engine listener: one frame of the dancer → one frame of sound, sent in chunks."""
        if self.listeners <= 0:
            self._pending.clear()
            return
        failure = None
        try:
            audio = self.instrument.render(positions[None])
        except Exception as exc:  # silence in its place keeps the page's stream whole; the engine reports it
            audio, failure = np.zeros((round(self.instrument.bank.config.sample_rate / self.instrument.exciter.fps), 2)), exc
        self.peak = max(self.peak, float(np.abs(audio).max()))
        self._pending.append(audio)
        if len(self._pending) >= self.chunk_frames:
            pcm = pcm16(np.concatenate(self._pending))
            self._pending.clear()
            self.send({"type": "pcm", "seq": self.sequence}, [pcm.tobytes()])
            self.sequence += 1
        if failure is not None:
            raise failure

    def close(self):
        self.engine.remove_listener(self.on_frame)
        super().close()


def rendered_audio(audio: np.ndarray, sample_rate: int = 48_000) -> widgets.Audio:
    """A player for a whole rendered performance (``audio (n, 2)`` in [−1, 1]), as a WAV file."""
    buffer = io.BytesIO()
    save_wav(audio, buffer, sample_rate)
    return widgets.Audio(value=buffer.getvalue(), format="wav", autoplay=False, loop=False)
