"""MIDI control of the instrument (extra ``[midi]``: mido, with python-rtmidi for ports).

A `MidiMapping` binds controller CCs to instrument parameters, each with its range and curve, and notes
to excitation kinds. In learn mode the next CC that moves binds to the parameter being learned. A
mapping is saved and loaded as JSON. Messages are mido `Message` objects (or anything with ``type``,
``channel``, ``control``/``note`` and ``value``/``velocity``), so mappings work and are tested without
a port.

`MidiInput` plays a mapping from a controller on its own thread and outlives the controller: when it
is unplugged the status says ``disconnected`` and the input waits for it to come back, keeping every
parameter where it was. It reads a MIDI port (mido with python-rtmidi) or raw MIDI bytes on a serial
line (``serial:/dev/ttyACM0`` or ``serial:/dev/ttyUSB0@31250``: DIY controllers that speak MIDI over a
USB serial chip).
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

from ..core.engine.background import Background, DeviceStatus
from ..core.errors import MidiError
from ..core.instrument import PARAMETERS
from ..core.instrument.excitation import KINDS

__all__ = ["MidiError", "PARAMETERS", "Binding", "MidiMapping", "MidiInput"]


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
        p = PARAMETERS[self.parameter]
        self.low = p.low if self.low is None else float(self.low)
        self.high = p.high if self.high is None else float(self.high)
        self.curve = p.curve if self.curve is None else self.curve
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

    @classmethod
    def faders(cls) -> "MidiMapping":
        """Every instrument parameter on the CC `PARAMETERS` gives it: a mapping that works with any
        controller before one is learned."""
        return cls([Binding(p.name, p.cc) for p in PARAMETERS.values()])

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


def _mido():
    try:
        import mido
    except ImportError:
        raise MidiError("MIDI needs the [midi] extra: pip install 'puppeteering-workbench[midi]'") from None
    return mido


def input_names() -> list[str]:
    """The MIDI input ports of this computer (empty when it has no MIDI system)."""
    try:
        return _mido().get_input_names()
    except MidiError:
        raise
    except Exception as exc:  # no backend (python-rtmidi) or no MIDI system (no ALSA sequencer)
        raise MidiError(f"no MIDI backend available ({exc}); install python-rtmidi") from None


class MidiInput(Background):
    """A controller on ``port`` plays ``mapping`` on ``instrument``, in the background, replug after replug.

    ``port``: a MIDI input port's name (None: the first there is) or ``serial:PATH[@BAUD]`` (raw MIDI bytes,
    115200 baud unless given). ``status``: ``connecting`` (not found yet), ``connected``, ``disconnected``
    (it went away), ``stopped``; while not connected it tries again every ``retry`` seconds; ``detail``
    says the last problem.
    """

    thread_name = "workbench-midi"

    def __init__(self, mapping: MidiMapping, instrument, port: str | None = None, retry: float = 0.5):
        self.mapping, self.instrument, self.port, self.retry = mapping, instrument, port, retry
        self.serial_path, self.baud = None, 115200
        if port is not None and port.startswith("serial:"):
            path, _, baud = port[len("serial:") :].partition("@")
            if not path or (baud and not baud.isdigit()):
                raise MidiError(f"a serial MIDI port is serial:PATH or serial:PATH@BAUD, got {port!r}")
            self.serial_path, self.baud = path, int(baud or self.baud)
        self.status, self.detail, self.connected_to = DeviceStatus.STOPPED, "", None
        self.messages = self.reconnects = 0
        self.last_parameter: str | None = None
        self._was_connected = False
        super().__init__()

    def _starting(self) -> None:
        _mido()
        if self.serial_path:
            try:
                import serial  # noqa: F401
            except ImportError:
                raise MidiError("MIDI on a serial line needs pyserial: pip install 'puppeteering-workbench[midi]'") from None

    def _stopped(self) -> None:
        self.status = DeviceStatus.STOPPED

    def _apply(self, message) -> None:
        self.messages += 1
        try:
            changed = self.mapping.handle(message, self.instrument)
        except Exception as exc:  # a message the instrument refuses must not end the input; the page says it
            self.detail = f"{message}: {exc}"
            self.instrument.problems.report("the MIDI controller", exc)
            return
        if changed is not None:
            self.last_parameter = changed

    def _run(self) -> None:
        self.status = DeviceStatus.CONNECTING
        while not self._stop.is_set():
            try:
                self._serve_serial() if self.serial_path else self._serve_port()
            except Exception as exc:  # the controller went away (or has not come yet): never the end
                self.detail = str(exc) or type(exc).__name__
            if self.status == DeviceStatus.CONNECTED:
                self.status, self.connected_to = DeviceStatus.DISCONNECTED, None
            self._stop.wait(self.retry)

    def _connected(self, name: str) -> None:
        if self._was_connected:
            self.reconnects += 1
        self._was_connected = True
        self.status, self.connected_to, self.detail = DeviceStatus.CONNECTED, name, ""

    def _serve_serial(self) -> None:
        import serial

        parser = _mido().Parser()
        with serial.Serial(self.serial_path, self.baud, timeout=0.05) as line:
            self._connected(self.serial_path)
            while not self._stop.is_set():
                parser.feed(line.read(256))  # bytes that are no MIDI are skipped by the parser
                for message in parser:
                    self._apply(message)

    def _serve_port(self) -> None:
        """A mido port (its messages arrive on the backend's thread); rtmidi says nothing when its device
        goes, so the port list is watched."""
        mido, names = _mido(), input_names()
        name = self.port if self.port is not None else (names[0] if names else None)
        if name is None or name not in names:
            raise MidiError(
                f"no MIDI input port {name!r}; ports: {', '.join(names) or 'none'}" if name else "no MIDI input ports"
            )
        with mido.open_input(name, callback=self._apply):
            self._connected(name)
            while not self._stop.wait(self.retry):
                if name not in input_names():
                    raise MidiError(f"MIDI port {name!r} went away")
