"""The record panel over a real engine and instrument: a take of about 2 s becomes a BVH of the frames
recorded, a WAV of the instrument played by that motion, a session file that replays, and a GIF; a
second take replaces the first; an empty take and a failing disk are said in the panel, and the dancer
goes on. (tests/test_record_page.py drives the same panel in a real page.)"""

import errno
import importlib.util
import time
import wave
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.core.instrument import Instrument, play
from workbench.core.performance.session import load_session, replay
from workbench.widgets import RecordPanel


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PUPPETEER_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def engine():
    engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))
    engine.start()
    # the clock's first steps are slow (kernels compiled, caches filled), and it catches up after them
    # (`LiveClock.CATCH_UP_S`): a take started then holds up to half a second more than its length
    time.sleep(1.0)
    yield engine
    engine.stop()


def panel_over(engine):
    """A panel whose downloads are caught here: ``panel.sent`` holds (name, mime, bytes) for each."""
    panel = RecordPanel(engine, Instrument(engine.motion.skeleton))
    panel.sent = []
    panel.download.send = lambda content, buffers: panel.sent.append((content["name"], content["mime"], bytes(buffers[0])))
    return panel


def take(panel, seconds):
    panel.toggle.value = True  # as a click on Record does
    time.sleep(seconds)
    panel.toggle.value = False


def download(panel, kind, tmp_path):
    panel.buttons[kind].click()
    name, mime, data = panel.sent[-1]
    (tmp_path / name).write_bytes(data)
    return tmp_path / name, mime


@pytest.mark.slow
def test_a_take_downloads_as_motion_sound_session_and_animation(engine, tmp_path):
    panel = panel_over(engine)
    assert panel.toggle.description == "● Record" and "Stop" in panel.toggle.tooltip
    take(panel, 2.2)
    assert panel.status.value == "" and panel.downloads.layout.display == "flex"
    frames = panel.frames
    assert 90 <= frames <= 130 and f"{frames} frames" in panel.line.value

    bvh, mime = download(panel, "motion", tmp_path)
    motion = wb.load_motion(bvh)
    assert bvh.suffix == ".bvh" and abs(motion.n_frames - frames) <= engine.hop
    assert np.isfinite(motion.rotations).all()

    path, mime = download(panel, "sound", tmp_path)
    with wave.open(str(path)) as w:
        assert mime == "audio/wav" and w.getnchannels() == 2 and w.getframerate() == 48_000
        audio = np.frombuffer(w.readframes(w.getnframes()), np.int16).reshape(-1, 2) / 32767
    assert abs(len(audio) / 48_000 - motion.n_frames / 50) <= 0.1
    assert np.abs(audio).max() > 0.01  # the dancer struck the filters: not silence
    # the instrument played by the recorded motion, from its first frame (one listener feeds both)
    expected, _ = play(motion.positions(), motion.skeleton)
    assert len(audio) == len(expected)
    assert np.corrcoef(audio.ravel(), expected.ravel())[0, 1] > 0.999
    assert panel.instrument.exciter.clock == 0  # the live instrument's filters were left alone

    path, mime = download(panel, "session", tmp_path)
    session = load_session(path)
    replayed, _ = replay(session, engine.model)
    assert mime == "application/json" and len(replayed) == session["steps"] * engine.hop
    assert frames - engine.hop <= len(replayed) <= frames + 3 * engine.hop  # the stepper runs a step or two ahead

    if importlib.util.find_spec("matplotlib") is not None:
        path, mime = download(panel, "animation", tmp_path)
        assert mime == "image/gif" and path.read_bytes()[:4] == b"GIF8"
    else:
        assert "animation" not in panel.buttons and "pip install matplotlib" in panel.downloads.children[-1].value
    names = {name.rsplit(".", 1)[0] for name, _, _ in panel.sent}
    assert len(names) == 1 and names.pop().startswith("performance-")

    first = panel.take_folder
    panel.toggle.value = True  # a second take: the first one's downloads go
    assert "take 1's downloads are replaced" in panel.line.value and panel.downloads.layout.display == "none"
    assert not first.exists()
    time.sleep(1.0)
    panel.toggle.value = False
    assert panel.line.value.startswith("Take 2:") and panel.downloads.layout.display == "flex"
    bvh, _ = download(panel, "motion", tmp_path)
    assert abs(wb.load_motion(bvh).n_frames - panel.frames) <= engine.hop
    folder = panel.folder.name
    panel.close()
    assert not Path(folder).exists() and engine.running


def test_stop_with_nothing_recorded_says_so():
    engine = wb.Engine(wb.load_model(), wb.load_motion("deepmimic:dance_a"))  # never started: nothing moves
    panel = panel_over(engine)
    panel.record()
    assert panel.toggle.value and "not moving" in panel.line.value
    panel.stop()
    assert not panel.toggle.value and panel.toggle.description == "● Record"
    assert "Nothing was recorded" in panel.line.value and panel.downloads.layout.display == "none"
    panel.close()


def test_a_failing_disk_is_shown_in_the_panel_and_the_dancer_goes_on(engine, tmp_path, monkeypatch):
    panel = panel_over(engine)
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setattr(RecordPanel, "take_folder", property(lambda self: blocked / "take"))
    panel.toggle.value = True
    assert "starting the recording failed" in panel.status.value and not panel.toggle.value
    assert "could not start" in panel.line.value
    monkeypatch.undo()

    panel.toggle.value = True
    assert panel.status.value == ""

    def full(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    panel._recorder.bvh.flush = full  # the disk fills up before the take's first write
    steps = engine.steps
    time.sleep(0.4)
    panel.toggle.value = False
    assert "No space left on device" in panel.status.value and "nothing to download" in panel.line.value
    assert panel.downloads.layout.display == "none"
    time.sleep(0.3)
    assert engine.running and engine.steps > steps + 3
    panel.close()


def test_the_take_sounds_as_the_instrument_is_played_meanwhile(engine, tmp_path):
    """Turning the volume down during a take is heard in the take's WAV from then on."""
    import wave

    panel = panel_over(engine)
    panel.toggle.value = True
    time.sleep(1.5)
    panel.instrument.set_parameter("master", 0.0)
    time.sleep(1.0)
    panel.toggle.value = False
    path, _ = download(panel, "sound", tmp_path)
    with wave.open(str(path)) as w:
        audio = np.frombuffer(w.readframes(w.getnframes()), np.int16).reshape(-1, 2)
    assert np.abs(audio[:48_000]).max() > 0  # the dancer played in the first second
    assert np.abs(audio[-24_000:]).max() == 0  # and was silent after the volume went to 0


def test_the_take_reads_the_live_instruments_settings_whole_under_its_lock(dance_a):
    """`Instrument.play_as` (the take's instrument following the live one) reads the configs and the exciting
    points under the live instrument's lock: while another thread holds it (a change half made), it waits."""
    import threading

    live, take = Instrument(dance_a.skeleton), Instrument(dance_a.skeleton)
    live.set_joints(["left_hand"])
    with live._lock:
        follower = threading.Thread(target=take.play_as, args=(live,))
        follower.start()
        follower.join(0.3)
        assert follower.is_alive()  # waiting for the change to be whole
    follower.join(2.0)
    assert take.exciter.config.joints == ("left_hand",) and take.points == live.points == [dance_a.skeleton.index("left_hand")]


def test_a_take_ended_while_a_frame_is_on_its_way_holds_that_frame_whole(engine, tmp_path):
    """Stop pressed while the clock's thread is between a frame's motion and its sound (held there 0.3 s):
    the stop waits for the frame, and the take's files hold the same frames, motion and sound (a stop that
    cut the frame in two left the sound a frame short of the motion, 105,600 samples against 106,560)."""
    import threading

    panel = panel_over(engine)
    panel.toggle.value = True
    time.sleep(0.5)
    sound, midway, go = panel._take_sound, threading.Event(), threading.Event()
    play_frame = sound.on_frame

    def slow(*args):  # the clock's thread: the frame's motion recorded, its sound still to come
        if not midway.is_set():
            midway.set()
            go.wait(5)
        play_frame(*args)

    sound.on_frame = slow
    assert midway.wait(5)
    threading.Timer(0.3, go.set).start()
    panel.toggle.value = False  # the kernel's thread: Stop
    bvh, _ = download(panel, "motion", tmp_path)
    path, _ = download(panel, "sound", tmp_path)
    with wave.open(str(path)) as w:
        assert w.getnframes() == wb.load_motion(bvh).n_frames * 960
