"""MIDI mappings driven by real mido messages (no port needed)."""

import mido
import pytest

import workbench as wb
from workbench.core.instrument import Instrument
from workbench.devices.midi import Binding, MidiError, MidiMapping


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
