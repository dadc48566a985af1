"""Live sound driven by the engine's clock, written to a stand-in for the sound card that plays by the
wall clock (`benchmarks/soak.py`'s `StandInCard`), as a card plays outside the process."""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.core.instrument import Instrument
from workbench.devices.audio import AudioError, LiveSound

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
from soak import StandInCard  # noqa: E402


@pytest.fixture()
def engine(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path))
    return wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_b"))


def test_the_engine_clock_feeds_the_card_without_underruns(engine):
    class Card(StandInCard):
        writers = set()

        def write(self, data):
            self.writers.add(threading.current_thread().name)
            return super().write(data)

    card = Card(48_000, 0.1)
    sound = LiveSound(engine, Instrument(engine.motion.skeleton), latency=0.1)
    played = []
    sound.taps.append(played.append)
    sound.start(stream=card)
    assert engine.running, "starting the sound starts the engine's clock"
    time.sleep(0.5)
    levels = []  # the card's buffer, every 10 ms for a second: full after each write, a frame less before the next
    for _ in range(100):
        levels.append((card.written - card.played()) / 48_000)
        time.sleep(0.01)
    sound.stop()
    engine.stop()
    audio = np.concatenate(played)
    assert sound.underruns == 0 and sound.dropped_samples == 0
    assert 0.09 <= max(levels) <= 0.1 + 0.02, "the card's buffer is kept as full as the latency asked, about one frame more"
    assert np.isfinite(audio).all() and 0 < np.abs(audio).max() <= 1.0 and sound.peak == np.abs(audio).max()
    assert sound._stream is None and not engine.listeners, "stopped: no card, no listener"
    assert card.writers == {threading.main_thread().name, "workbench-engine"}, (
        "the silence is written as the card starts, every frame on the clock's thread: no thread waits in between"
    )


@pytest.mark.parametrize("latency, heard", [(0.1, True), (0.4, False)])
def test_the_card_plays_on_while_the_whole_process_is_stopped(engine, latency, heard):
    """The process stopped for 0.25 s (SIGSTOP: every thread): the card's buffer runs dry
    if it holds less than that, and carries the sound over the stall if it holds more."""
    card = StandInCard(48_000, latency)
    sound = LiveSound(engine, Instrument(engine.motion.skeleton), latency=latency, max_latency=0.2)
    sound.start(stream=card)
    time.sleep(latency + 0.3)  # the card's buffer full
    subprocess.run(["sh", "-c", f"kill -STOP {os.getpid()}; sleep 0.25; kill -CONT {os.getpid()}"], check=True)
    time.sleep(0.5)
    level = (card.written - card.played()) / 48_000
    sound.stop()
    engine.stop()
    assert sound.underruns == (1 if heard else 0), sound.underruns
    assert heard or sound.dropped_samples == 0, "carried over the stall, every frame is played"
    assert latency - 0.03 <= level <= latency + 0.03, f"the card's buffer as full as before, run dry or not: {level}"


def test_sound_the_card_cannot_take_waits_no_longer_than_max_latency_and_the_clock_keeps_time(engine):
    class StoppedCard(StandInCard):  # takes the first writes, then plays no more: its buffer stays full
        def played(self):
            return 0

    sound = LiveSound(engine, Instrument(engine.motion.skeleton), latency=0.1, max_latency=0.2)
    sound.start(stream=StoppedCard(48_000, 0.1))
    time.sleep(0.3)
    first, began = engine.steps, time.perf_counter()
    time.sleep(1.0)
    frames_per_s = (engine.steps - first) * engine.hop / (time.perf_counter() - began)
    queued, dropped = sound._queued, sound.dropped_samples
    sound.stop()
    engine.stop()
    assert queued <= 0.2 * 48_000 + 960 and dropped > 0
    assert 40 <= frames_per_s <= 60, f"the clock, which writes to the card, never waits for it: {frames_per_s:.1f} fps"


def test_a_card_that_fails_while_playing_is_reported_and_the_dancer_goes_on(engine):
    class Unplugged(StandInCard):  # plays, then is pulled out
        def write(self, data):
            if self.written > 0.3 * self.rate:
                raise OSError("Unanticipated host error [PaErrorCode -9999]")
            return super().write(data)

    sound = LiveSound(engine, Instrument(engine.motion.skeleton), latency=0.1)
    sound.start(stream=Unplugged(48_000, 0.1))
    time.sleep(0.6)
    steps = engine.steps
    time.sleep(0.3)
    still_running = engine.running and engine.steps > steps
    sound.stop()
    engine.stop()
    assert still_running, "the dancer goes on without the card"
    [problem] = engine.problems.latest()
    assert problem.where == "the sound card" and "Unanticipated host error" in problem.message and problem.count > 1


def test_missing_sound_library_is_a_clear_error(engine, monkeypatch):
    monkeypatch.setitem(sys.modules, "sounddevice", None)  # as if not installed
    sound = LiveSound(engine, Instrument(engine.motion.skeleton))
    with pytest.raises(AudioError, match=r"\[audio\] extra"):
        sound.start()
    assert not engine.running and len(engine.listeners) == 0


@pytest.mark.parametrize("setting", ["latency", "max_latency"])
def test_no_latency_is_refused_by_name(engine, setting):
    with pytest.raises(AudioError, match=rf"^{setting} \(0 s\) must be more than 0"):
        LiveSound(engine, Instrument(engine.motion.skeleton), **{setting: 0})


def test_a_card_that_will_not_start_is_a_clear_error(engine):
    class Unplugged(StandInCard):
        def start(self):
            raise OSError("Device unavailable [PaErrorCode -9985]")

    sound = LiveSound(engine, Instrument(engine.motion.skeleton))
    with pytest.raises(AudioError, match="cannot start the sound output.*Device unavailable"):
        sound.start(stream=Unplugged(48_000, 0.1))
    assert not engine.running and len(engine.listeners) == 0 and sound._stream is None
