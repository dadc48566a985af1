"""Fault injection while the whole live chain plays (the soak's `LiveChain`): what the room throws at a
show. Nothing crashes, nothing hangs, the dancer keeps dancing, the status says what happened."""

import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("serial")
pytest.importorskip("pythonosc")
sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))

from pythonosc.udp_client import SimpleUDPClient  # noqa: E402
from soak import LiveChain  # noqa: E402

import workbench as wb  # noqa: E402
from workbench.core.engine.controls import MAX_ITERATIONS  # noqa: E402
from workbench.core.instrument import PARAMETERS  # noqa: E402


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    import os

    os.environ["PUPPETEER_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    chain = LiveChain().start()
    yield chain
    chain.stop()


def wait_for(condition, timeout=8.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.02)
    return condition()


def still_dancing(chain, seconds=1.0):
    """Steps keep coming at the clock's pace, and nothing became NaN."""
    before = chain.engine.steps
    time.sleep(seconds)
    return chain.engine.steps - before >= 0.7 * seconds * 50 / 4 and chain.bad == 0 and chain.engine.running


def test_sensor_unplugged_and_plugged_in_again(chain):
    reconnects = chain.sensor.reconnects
    assert wait_for(lambda: chain.sensor.status == "connected")
    chain.simulator.disappear()
    assert wait_for(lambda: chain.sensor.status == "disconnected")
    assert still_dancing(chain) and chain.engine.controls.reaches  # on_loss="hold": the hand keeps its target
    chain.simulator.reappear()
    assert wait_for(lambda: chain.sensor.status == "connected" and chain.sensor.fresh)
    assert chain.sensor.reconnects == reconnects + 1


@pytest.mark.slow
def test_midi_controller_vanishing_and_coming_back(chain):
    """The controller's cable pulled mid-show: the instrument keeps what was played, the status says so,
    and the faders play again once it is back."""
    reconnects = chain.midi.reconnects

    def played():  # the config is swapped whole at every change: read it anew each time
        config = chain.instrument.bank.config
        return config.coupling_horizontal, config.t60, config.master

    assert wait_for(lambda: chain.midi.status == "connected" and chain.midi.messages > 0)
    chain.controller.unplug()
    assert wait_for(lambda: chain.midi.status == "disconnected")
    held = played()
    assert still_dancing(chain, 2.5), "the conductor's faders go nowhere meanwhile"
    assert played() == held
    chain.controller.plug()
    assert wait_for(lambda: chain.midi.status == "connected")
    assert chain.midi.reconnects == reconnects + 1
    assert wait_for(lambda: played() != held), "played again"


def test_garbage_and_over_run_storms_on_the_serial_line(chain):
    retried = chain.sensor.retried
    for _ in range(5):
        chain.simulator.garbage(300)
        chain.simulator.overrun(40)  # more EE 07 in a row than one request retries: errors, then start-up again
        time.sleep(0.2)
    assert chain.sensor.retried > retried
    assert still_dancing(chain)
    assert wait_for(lambda: chain.sensor.status == "connected" and chain.sensor.fresh)


@pytest.mark.slow
def test_a_flood_of_malformed_osc_packets(chain):
    malformed, port = chain.bridge.malformed, chain.bridge.listen_on
    rng = np.random.default_rng(0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as flood:
        for k in range(10_000):  # at full speed
            flood.sendto(rng.integers(0, 256, rng.integers(1, 200), dtype=np.uint8).tobytes(), port)
    assert still_dancing(chain)
    assert wait_for(lambda: chain.bridge.malformed > malformed + 1000)  # (the OS may drop some of a flood)
    SimpleUDPClient(*port).send_message("/workbench/latent/walk", 0.02)
    assert wait_for(lambda: chain.engine.controls.random_walk == pytest.approx(0.02)), "still listening after the flood"


def test_parameter_changes_from_three_threads_at_once(chain):
    engine, instrument, problems = chain.engine, chain.instrument, []

    def hammer(seed):
        rng = np.random.default_rng(seed)
        for _ in range(300):
            try:
                what = rng.integers(5)
                if what == 0:
                    engine.set_orientation("right_shoulder", euler=rng.uniform(-180, 180, 3), enc=int(rng.integers(1, 8)))
                elif what == 1:
                    engine.set_iterations(int(rng.integers(1, 8)), int(rng.integers(0, 8)))  # int > enc is refused
                elif what == 2:
                    engine.set_reach(
                        "left_hand", rng.uniform(-80, 80, 3), png=int(rng.integers(1, 30)), sca=float(rng.uniform(-1, 1))
                    )
                elif what == 3:
                    instrument.set_parameter(str(rng.choice(list(PARAMETERS))), float(rng.uniform(-10, 10)))
                else:
                    engine.set_playhead(increment=int(rng.integers(-4, 5)))
            except wb.ControlError:
                pass
            except Exception as exc:  # anything else is a bug
                problems.append(exc)

    threads = [threading.Thread(target=hammer, args=(seed,)) for seed in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert problems == []
    c = engine.controls
    assert c.int <= c.enc  # never half-applied: the cross-field rule holds
    assert still_dancing(chain)
    engine.clear_reach("left_hand")
    engine.set_playhead(increment=4)


@pytest.mark.slow
def test_every_parameter_at_its_limit_at_once(chain):
    engine, instrument = chain.engine, chain.instrument
    for name, p in PARAMETERS.items():
        instrument.set_parameter(name, p.high)
    instrument.set_kind("noise")
    instrument.set_joints(list(engine.motion.skeleton.names))  # every point excites
    engine.set_iterations(enc=MAX_ITERATIONS, int=MAX_ITERATIONS)
    engine.set_orientation("chest", euler=(180, -180, 180))
    engine.set_reach("left_hand", (1e4, -1e4, 1e4), png=50, sca=1.0)
    engine.set_latent_offset(np.full(engine.model.config.latent_dim, 1e6))
    engine.set_random_walk(10.0)
    engine.set_playhead(increment=-8)
    time.sleep(4.0)  # each step is now very slow: the clock falls behind, but nothing breaks
    assert chain.engine.running and chain.bad == 0
    assert chain.sound.peak <= 1.0
    defaults = {"bank": wb.BankConfig(), "exciter": wb.ExciterConfig()}
    for name, p in PARAMETERS.items():  # and back to a playable state
        instrument.set_parameter(name, getattr(defaults[p.owner], name))
    instrument.set_kind("impulse")
    instrument.set_joints(wb.ExciterConfig().joints)
    engine.set_latent_offset(None)
    engine.set_random_walk(0.0)
    engine.set_iterations(enc=1, int=1)
    engine.clear_orientation()
    engine.clear_reach("left_hand")
    engine.set_playhead(increment=4)
    assert still_dancing(chain, 2.0)


def test_after_all_that_nothing_leaked(chain):
    r = chain.result()
    assert r["nan_or_inf"] == 0 and r["audio_peak"] <= 1.0
    assert r["threads_end"] == r["threads_start"], r
    assert r["rss_end_mb"] - r["rss_start_mb"] < 100, r
