"""One error family for everything a user can get wrong: the message names the file, field or value.

Every class is here, one for each kind of failure, so that a caller can catch exactly what it can mend
(a `SensorError` says the port or the chip, a `ControlError` the value) and a newcomer finds them all in
one place; the modules that raise them re-export their own. `require_torch` is the one check for the
optional training install, so that every part that trains says the same one line without it."""

import importlib.util


class WorkbenchError(Exception):
    """Base of every error the workbench raises on purpose."""


class MotionFileError(WorkbenchError, ValueError):
    """A motion file (BVH, DeepMimic) that cannot be read; names the file and, where known, the line."""

    def __init__(self, path, message, line=None):
        self.path = str(path)
        self.line = line
        where = self.path if line is None else f"{self.path}, line {line}"
        super().__init__(f"{where}: {message}")


class SkeletonError(WorkbenchError, KeyError):
    """A joint name that the skeleton does not have, or a skeleton that cannot serve a request."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0])


class ModelFileError(WorkbenchError, ValueError):
    """A model directory, weights file or model card that cannot be used; names the file and field."""

    def __init__(self, path, message):
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class ClockError(WorkbenchError, RuntimeError):
    """An offline step or render asked of an engine whose live clock is stepping it."""


class ControlError(WorkbenchError, ValueError):
    """A control value that cannot be applied; the message names the parameter and the value."""


class OptionError(WorkbenchError, ValueError):
    """A command-line option whose value cannot be used (a token, a port, a frame range, an address)."""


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
        super().__init__(f"{what} needs {module}, which is not installed here: pip install 'puppeteering-workbench[{extra}]' "
                         f"(in a clone of the repository: pip install -e '.[{extra}]')")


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
