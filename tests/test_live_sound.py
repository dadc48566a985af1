"""Live sound driven by the engine's clock, with the sound card's pace played by a thread."""

import sys
import threading
import time

import numpy as np
import pytest

import workbench as wb
from workbench.core.instrument import Instrument
from workbench.devices.audio import AudioError, LiveSound


@pytest.fixture()
def engine(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path))
    return wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_b"))


def test_the_engine_clock_feeds_the_sound_card_without_underruns(engine):
    sound = LiveSound(engine, Instrument(engine.motion.skeleton), block=256, max_latency=0.2)
    engine.add_listener(sound.on_frame)
    engine.start()
    time.sleep(0.1)  # the first frames arrive
    played, stop = [], threading.Event()

    def card():  # a sound card pulling 256 frames every 5.3 ms
        period, deadline = 256 / 48_000, time.perf_counter()
        while not stop.is_set():
            out = np.empty((256, 2), dtype=np.float32)
            sound.fill(out)
            played.append(out)
            deadline += period
            time.sleep(max(0.0, deadline - time.perf_counter()))

    thread = threading.Thread(target=card)
    thread.start()
    time.sleep(1.5)
    stop.set()
    thread.join()
    engine.stop()
    audio = np.concatenate(played)
    assert sound.underruns <= 3, sound.underruns
    assert np.isfinite(audio).all() and np.abs(audio).max() <= 1.0 and np.abs(audio).max() > 0
    assert sound._buffered <= 0.2 * 48_000 + 960


def test_missing_sound_library_is_a_clear_error(engine, monkeypatch):
    monkeypatch.setitem(sys.modules, "sounddevice", None)  # as if not installed
    sound = LiveSound(engine, Instrument(engine.motion.skeleton))
    with pytest.raises(AudioError, match=r"\[audio\] extra"):
        sound.start()
    assert not engine.running and len(engine.listeners) == 0


def test_the_cushion_fills_before_playing_and_again_after_an_underrun(engine):
    sound = LiveSound(engine, Instrument(engine.motion.skeleton), cushion=0.06)  # 2,880 samples, three frames
    positions = engine.motion.positions()
    frame = iter(range(10_000))

    def produce(frames):
        for _ in range(frames):
            k = next(frame)
            sound.on_frame(k, None, positions[k % len(positions)])

    def play(blocks):
        out = np.ones((blocks, 256, 2), dtype=np.float32)
        for block in out:
            sound.fill(block)
        return out

    assert not play(3).any() and sound.underruns == 0, "waiting for the cushion is silence, not an underrun"
    produce(2)
    assert not play(1).any() and sound._buffered == 2 * 960, "two frames are not yet the cushion"
    produce(1)
    play(1)
    assert sound._buffered == 3 * 960 - 256 and sound.underruns == 0
    for k in range(20):  # the clock and the card at one pace: four frames of 960 samples, fifteen blocks of 256
        produce(1)
        play(3 if k % 4 == 3 else 4)
    assert sound.underruns == 0
    held = sound._buffered
    play(held // 256)  # the clock's thread stalls for as long as the cushion holds: not heard
    assert sound.underruns == 0
    play(2)  # longer: heard once, then silence while the cushion fills again
    assert sound.underruns == 1 and not sound._playing
    produce(2)
    assert not play(3).any() and sound.underruns == 1 and sound._buffered == 2 * 960


def test_a_cushion_as_long_as_the_latency_allowed_is_refused(engine):
    with pytest.raises(AudioError, match=r"cushion \(0.2 s\) must be .* less than max_latency \(0.2 s\)"):
        LiveSound(engine, Instrument(engine.motion.skeleton), cushion=0.2, max_latency=0.2)
