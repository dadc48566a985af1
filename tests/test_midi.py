"""MIDI mappings driven by real mido messages (no port needed)."""

import time

import mido
import pytest

import workbench as wb
from workbench.core.instrument import Instrument
from workbench.devices.midi import Binding, MidiError, MidiInput, MidiMapping
from workbench.devices.pty_port import PtyPort


@pytest.fixture()
def instrument(dance_a):
    return Instrument(dance_a.skeleton)


def cc(control, value, channel=0):
    return mido.Message("control_change", control=control, value=value, channel=channel)


def test_ccs_change_their_parameters_within_range_and_curve(instrument):
    mapping = MidiMapping([Binding("coupling_horizontal", 20), Binding("t60", 21, channel=1)])
    assert mapping.handle(cc(20, 127), instrument) == "coupling_horizontal"
    assert instrument.bank.config.coupling_horizontal == pytest.approx(0.2)
    mapping.handle(cc(20, 0), instrument)
    assert instrument.bank.config.coupling_horizontal == 0.0
    assert mapping.handle(cc(21, 64, channel=0), instrument) is None  # wrong channel
    mapping.handle(cc(21, 0, channel=1), instrument)
    low = instrument.bank.config.t60
    mapping.handle(cc(21, 127, channel=1), instrument)
    high = instrument.bank.config.t60
    mapping.handle(cc(21, 64, channel=1), instrument)
    assert (low, high) == (pytest.approx(0.05), pytest.approx(5.0))
    assert instrument.bank.config.t60 == pytest.approx((0.05 * 5.0) ** 0.5, rel=0.03), "exp: the middle is the geometric mean"


def test_notes_choose_the_excitation_kind(instrument):
    mapping = MidiMapping()
    assert mapping.handle(mido.Message("note_on", note=38, velocity=90), instrument) == "kind"
    assert instrument.exciter.config.kind == "noise"
    assert mapping.handle(mido.Message("note_on", note=37, velocity=0), instrument) is None  # a note-off


def test_learn_mode_binds_the_next_cc_and_round_trips_through_json(instrument, tmp_path):
    mapping = MidiMapping()
    mapping.learn("drive")
    mapping.handle(cc(74, 10, channel=2), instrument)
    assert [(b.parameter, b.control, b.channel) for b in mapping.bindings] == [("drive", 74, 2)]
    mapping.save(tmp_path / "map.json")
    again = MidiMapping.load(tmp_path / "map.json")
    assert [vars(b) for b in again.bindings] == [vars(b) for b in mapping.bindings] and again.notes == mapping.notes
    again.handle(cc(74, 127, channel=2), instrument)
    assert instrument.bank.config.drive == pytest.approx(20.0)


def test_bad_mappings_are_named(tmp_path):
    with pytest.raises(MidiError, match="unknown parameter 'volume'"):
        Binding("volume", 7)
    with pytest.raises(MidiError, match="unknown excitation kind 'laser'"):
        MidiMapping(notes={40: "laser"})
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(MidiError, match="not a MIDI mapping file"):
        MidiMapping.load(tmp_path / "bad.json")
    assert isinstance(MidiError("x"), wb.WorkbenchError)


def wait_for(condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_a_serial_controller_plays_the_instrument_and_survives_being_unplugged(instrument):
    """A controller sending raw MIDI on a real pty: it plays, vanishes, comes back under the same name."""
    controller = PtyPort("ttyMIDI")
    controller.plug()
    midi = MidiInput(MidiMapping([Binding("coupling_horizontal", 1)]), instrument, f"serial:{controller.path}", retry=0.1)
    try:
        midi.start()
        assert wait_for(lambda: midi.status == "connected"), (midi.status, midi.detail)
        controller.write(bytes([0x55, 0xF7]) + bytes(cc(1, 127).bytes()))  # stray bytes first: skipped
        assert wait_for(lambda: instrument.bank.config.coupling_horizontal == pytest.approx(0.2)), midi.detail
        assert midi.last_parameter == "coupling_horizontal"

        controller.unplug()
        assert wait_for(lambda: midi.status == "disconnected"), midi.status
        assert midi.detail, "the status says what happened"
        assert instrument.bank.config.coupling_horizontal == pytest.approx(0.2), "what was played stays"

        controller.plug()
        assert wait_for(lambda: midi.status == "connected"), (midi.status, midi.detail)
        assert midi.reconnects == 1
        controller.write(bytes(cc(1, 0).bytes()))
        assert wait_for(lambda: instrument.bank.config.coupling_horizontal == 0.0)
    finally:
        midi.stop()
        controller.remove()
    assert midi.status == "stopped" and not midi._thread


def test_a_controller_that_is_not_there_is_waited_for_and_said(instrument, tmp_path):
    with pytest.raises(MidiError, match="serial:PATH or serial:PATH@BAUD"):
        MidiInput(MidiMapping(), instrument, "serial:/dev/ttyACM0@fast")
    missing = tmp_path / "ttyACM9"
    midi = MidiInput(MidiMapping(), instrument, f"serial:{missing}", retry=0.05).start()
    try:
        assert wait_for(lambda: midi.status == "connecting" and "ttyACM9" in midi.detail), (midi.status, midi.detail)
    finally:
        midi.stop()
    named = MidiInput(MidiMapping(), instrument, "Launch Control XL", retry=0.05).start()  # no MIDI system here, or no such port
    try:
        assert wait_for(
            lambda: named.status == "connecting" and ("Launch Control XL" in named.detail or "backend" in named.detail)
        )
    finally:
        named.stop()


def test_the_default_faders_take_the_ccs_the_table_states_each_once():
    from workbench.core.instrument import PARAMETERS
    from workbench.widgets.instrument_controls import InstrumentControls

    assert {b.parameter: b.control for b in MidiMapping.faders().bindings} == {p.name: p.cc for p in PARAMETERS.values()}
    assert len({p.cc for p in PARAMETERS.values()}) == len(PARAMETERS)
    panel = InstrumentControls(wb.Instrument(wb.load_motion("deepmimic:dance_a").skeleton))
    assert {name: (s.description, s.tooltip) for name, s in panel.sliders.items()} == {
        p.name: (p.label, p.tooltip) for p in PARAMETERS.values()
    }  # the panel's words are the table's


def test_a_message_the_instrument_refuses_and_a_failing_view_are_reported_and_the_input_goes_on(dance_a, monkeypatch):
    """The instrument's watchers are the family's callbacks: a view that raises is reported to the instrument's
    problems (the engine's, on the page) and the change made by the controller stands."""
    problems = wb.Engine(wb.load_model(), dance_a).problems
    instrument = Instrument(dance_a.skeleton, problems=problems)

    def broken_view(inst):
        raise RuntimeError("a view that broke")

    instrument.watch(broken_view)
    midi = MidiInput(MidiMapping.faders(), instrument)
    midi._apply(cc(6, 0))  # the master fader, which the broken view is told of
    assert instrument.parameter("master") == 0.0
    monkeypatch.setattr(instrument, "set_parameter", lambda *a: (_ for _ in ()).throw(wb.ControlError("refused")))
    midi._apply(cc(6, 127))
    midi._apply(cc(6, 64))
    assert midi.messages == 3
    reported = {p.where.rpartition(".")[2]: p for p in problems.latest()}  # a listener's place is its name
    assert "a view that broke" in reported["broken_view"].message
    assert reported["the MIDI controller"].message == "ControlError: refused" and reported["the MIDI controller"].count == 2
