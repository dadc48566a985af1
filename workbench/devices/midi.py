"""MIDI control of the instrument (extra ``[midi]``: mido, with python-rtmidi for ports).

A `MidiMapping` binds controller CCs to instrument parameters, each with its range and curve, and notes
to excitation kinds. In learn mode the next CC that moves binds to the parameter being learned. A
mapping is saved and loaded as JSON. Messages are mido `Message` objects (or anything with ``type``,
``channel``, ``control``/``note`` and ``value``/``velocity``), so mappings work and are tested without
a port; `open_input` connects a real port and says clearly what is missing when it cannot.
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

from ..core.errors import WorkbenchError
from ..core.excitation import KINDS
from ..core.instrument import PARAMETERS

__all__ = ["MidiError", "PARAMETERS", "Binding", "MidiMapping", "open_input"]


class MidiError(WorkbenchError):
    """A MIDI library, port or mapping file that cannot be used."""


@dataclass
class Binding:
    """CC ``control`` on ``channel`` (None: any) plays ``parameter`` between ``low`` and ``high``."""

    parameter: str
    control: int
    channel: int | None = None
    low: float | None = None
    high: float | None = None
    curve: str | None = None

    def __post_init__(self):
        if self.parameter not in PARAMETERS:
            raise MidiError(f"unknown parameter {self.parameter!r}; MIDI can play: {', '.join(PARAMETERS)}")
        _, _, low, high, curve = PARAMETERS[self.parameter]
        self.low = low if self.low is None else float(self.low)
        self.high = high if self.high is None else float(self.high)
        self.curve = curve if self.curve is None else self.curve
        if self.curve not in ("linear", "exp"):
            raise MidiError(f"curve of {self.parameter!r} must be 'linear' or 'exp', got {self.curve!r}")
        if self.curve == "exp" and not (self.low > 0 and self.high > 0):
            raise MidiError(f"an 'exp' curve needs a positive range, {self.parameter!r} has {self.low}..{self.high}")
        if not 0 <= self.control <= 127:
            raise MidiError(f"CC number must be 0..127, got {self.control}")

    def value(self, cc_value: int) -> float:
        """The parameter value for a CC value 0..127 (clamped)."""
        t = min(max(cc_value, 0), 127) / 127
        if self.curve == "exp":
            return self.low * math.exp(t * math.log(self.high / self.low))
        return self.low + t * (self.high - self.low)


class MidiMapping:
    """CC bindings and note → excitation kind, applied to an `Instrument`'s bank and exciter configs."""

    def __init__(self, bindings=(), notes: dict[int, str] | None = None):
        self.bindings: list[Binding] = list(bindings)
        self.notes = {36: "impulse", 37: "chain", 38: "noise"} if notes is None else {int(k): v for k, v in notes.items()}
        for kind in self.notes.values():
            if kind not in KINDS:
                raise MidiError(f"note mapped to unknown excitation kind {kind!r}; kinds: {', '.join(KINDS)}")
        self.learning: str | None = None
        self._lock = threading.Lock()

    def learn(self, parameter: str) -> None:
        """Bind ``parameter`` to whichever CC moves next."""
        Binding(parameter, 0)  # validates the name
        self.learning = parameter

    def handle(self, message, instrument) -> str | None:
        """Apply one message; return the parameter (or ``kind``) it changed, or None."""
        with self._lock:
            kind = getattr(message, "type", None)
            if kind == "control_change":
                if self.learning is not None:
                    self.bindings = [b for b in self.bindings if b.parameter != self.learning]
                    self.bindings.append(Binding(self.learning, message.control, message.channel))
                    self.learning = None
                for binding in self.bindings:
                    if binding.control == message.control and binding.channel in (None, message.channel):
                        instrument.set_parameter(binding.parameter, binding.value(message.value))
                        return binding.parameter
            elif kind == "note_on" and getattr(message, "velocity", 0) > 0 and message.note in self.notes:
                instrument.set_kind(self.notes[message.note])
                return "kind"
        return None

    def to_json(self) -> str:
        return json.dumps({"bindings": [asdict(b) for b in self.bindings], "notes": self.notes}, indent=1)

    def save(self, path) -> None:
        Path(path).write_text(self.to_json() + "\n")

    @classmethod
    def load(cls, path) -> "MidiMapping":
        try:
            data = json.loads(Path(path).read_text())
            return cls([Binding(**b) for b in data["bindings"]], data.get("notes"))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise MidiError(f"{path}: not a MIDI mapping file ({exc})") from None


def open_input(name: str | None, mapping: MidiMapping, instrument):
    """Open a MIDI input port (the first one when ``name`` is None) that applies ``mapping``."""
    try:
        import mido
    except ImportError:
        raise MidiError("MIDI needs the [midi] extra: pip install 'puppeteering-workbench[midi]'") from None
    try:
        names = mido.get_input_names()
    except Exception as exc:  # no backend (python-rtmidi) or no MIDI system
        raise MidiError(f"no MIDI backend available ({exc}); install python-rtmidi") from None
    if not names:
        raise MidiError("no MIDI input ports found; connect a controller")
    if name is not None and name not in names:
        raise MidiError(f"no MIDI input port {name!r}; ports: {', '.join(names)}")
    return mido.open_input(name or names[0], callback=lambda message: mapping.handle(message, instrument))
