"""One error family for everything a user can get wrong: the message names the file, field or value."""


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
