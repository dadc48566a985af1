"""One error family for everything a user can get wrong: the message names the file, field or value.

Every class is here, one for each kind of failure, so that a caller can catch exactly what it can mend
(a `SensorError` says the port or the chip, a `ControlError` the value) and a newcomer finds them all in
one place; the modules that raise them re-export their own. `require_torch` is the one check for the
optional training install, so that every part that trains says the same one line without it."""

import dataclasses
import importlib.util
import math


class WorkbenchError(Exception):
    """Base of every error the workbench raises on purpose."""


class MotionFileError(WorkbenchError, ValueError):
    """A motion file (BVH, DeepMimic) that cannot be read, or written as asked; names the file and, where
    known, the line."""

    def __init__(self, path, message, line=None):
        self.path = str(path)
        self.line = line
        where = self.path if line is None else f"{self.path}, line {line}"
        super().__init__(f"{where}: {message}")


class SkeletonError(WorkbenchError, KeyError, ValueError):
    """A joint name that the skeleton does not have, a joint tree that is not one (parents, offsets, names),
    or a skeleton that cannot serve a request. A KeyError for the names, a ValueError for the tree."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0])


class ModelFileError(WorkbenchError, ValueError):
    """A model directory, weights file or model card that cannot be used; names the file and field."""

    def __init__(self, path, message):
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class ArrayError(WorkbenchError, ValueError):
    """An array that the maths cannot use: the wrong shape (quaternions, Euler angles, forward kinematics,
    a model's windows and latents, the blender's sequences, the bank's excitation), values that are not
    finite, or an Euler sequence not understood; names the argument, what it must be and what it got."""


class ClockError(WorkbenchError, RuntimeError):
    """An offline step or render asked of an engine whose live clock is stepping it."""


class StillRunningError(WorkbenchError, RuntimeError):
    """A start while the thread of the last run, told to stop, has not ended (a step or read still under way)."""


class ControlError(WorkbenchError, ValueError):
    """A control value that cannot be applied; the message names the parameter and the value."""


class OptionError(WorkbenchError, ValueError):
    """A command-line option whose value cannot be used (a token, a port, a frame range, an address)."""


class ConfigError(WorkbenchError, ValueError):
    """A model or training setting (`ModelConfig`, `TrainConfig`) that cannot be used, found when the config
    is made; ``field`` names it (the command line says it as ``--field-name``), ``need`` what it must be."""

    def __init__(self, owner: str, field: str, value, need: str):
        self.field, self.value, self.need = field, value, need
        super().__init__(f"{owner}.{field} = {value!r}: {need}")

    @classmethod
    def check(cls, config, rules: dict) -> None:
        """Raise for the first field of ``config`` whose value fails its rule: ``{field: (ok(value), need)}``."""
        for field, (ok, need) in rules.items():
            value = getattr(config, field)
            if not ok(value):
                raise cls(type(config).__name__, field, value, need)


def setting(default, help: str, **kwargs):
    """A field of a config dataclass with its reason in words, the one place that reason is written: the
    command line's ``--help`` shows it (``field(metadata={"help": ...})``)."""
    return dataclasses.field(default=default, metadata={"help": help}, **kwargs)


def whole(least: int):
    """A rule of `ConfigError.check`: a whole number of at least ``least``."""
    return (
        lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= least
    ), f"must be a whole number of at least {least}"


def number(least: float = 0.0, above: bool = False, most: float | None = None):
    """A rule of `ConfigError.check`: a finite number of at least (or, with ``above``, more than) ``least``,
    and at most ``most``."""

    def ok(v):
        return (
            isinstance(v, (int, float))
            and not isinstance(v, bool)
            and math.isfinite(v)
            and (v > least if above else v >= least)
            and (most is None or v <= most)
        )

    words = f"more than {least:g}" if above else f"at least {least:g}"
    return ok, f"must be a number {words}" + (f" and at most {most:g}" if most is not None else "")


class TrainingError(WorkbenchError, ValueError):
    """Training or evaluation that has nothing to work on: no motion, no windows, no checkpoint to resume."""


class ExportError(WorkbenchError):
    """A take that cannot be written: an unknown format, or a library or program it needs is missing."""


class SessionError(WorkbenchError):
    """A session file that cannot be read or replayed; names the file and the field."""


class AudioError(WorkbenchError):
    """Sound output that cannot start: a missing library, PortAudio or device."""


class MidiError(WorkbenchError):
    """A MIDI library, port or mapping file that cannot be used."""


class OscError(WorkbenchError):
    """OSC that cannot start (python-osc missing, a port in use) or a message that cannot be applied."""


class SensorError(WorkbenchError):
    """A sensor that cannot be used: no pyserial, no port, replies that make no sense."""


class NotABno055Error(SensorError):
    """Something answers on the port, but not as a BNO055 does (another chip, a wrong baud rate or protocol)."""


class BusError(SensorError):
    """The chip answered ``EE status``: a BNO055 that refused a request."""

    def __init__(self, status: int, message: str):
        self.status = status
        super().__init__(message)


class NotInstalledError(WorkbenchError, ImportError):
    """A part of the workbench whose optional install is missing (training needs PyTorch); says the command."""

    def __init__(self, what: str, module: str, extra: str):
        self.module, self.extra = module, extra
        super().__init__(
            f"{what} needs {module}, which is not installed here: pip install 'puppeteering-workbench[{extra}]' "
            f"(in a clone of the repository: pip install -e '.[{extra}]')"
        )


def require_torch(what: str, load: bool = True):
    """PyTorch, imported, or a `NotInstalledError` that says ``what`` needs it and how to install it.

    With ``load=False`` it is only looked for (a process that trains elsewhere need not load it)."""
    if not load:
        if importlib.util.find_spec("torch") is None:
            raise NotInstalledError(what, "PyTorch", "train")
        return None
    try:
        import torch
    except ImportError:
        raise NotInstalledError(what, "PyTorch", "train") from None
    return torch
