"""Puppeteering workbench: interactive control of an artificial dancer.

>>> import workbench as wb
>>> motion = wb.load_motion("deepmimic:dance_a")
"""

from .core import (
    COMMON_NAMES,
    FPS,
    PAPER_ALONE,
    ROLES,
    ArrayError,
    BankConfig,
    CameraPuppeteer,
    ClockError,
    ConfigError,
    ControlError,
    Engine,
    Event,
    Exciter,
    ExciterConfig,
    ExportError,
    Frames,
    HopNotch,
    Instrument,
    LatentIndex,
    ModalBank,
    Model,
    ModelConfig,
    ModelFileError,
    Motion,
    MotionFileError,
    NotInstalledError,
    Orient,
    ReachTarget,
    Roles,
    Skeleton,
    SkeletonError,
    StillRunningError,
    StreamBlender,
    TrainConfig,
    TrainingError,
    WorkbenchError,
    blend_sequences,
    check_motion_fits,
    evaluate,
    find_roles,
    forward_kinematics,
    forward_kinematics_with_rotations,
    hann_window,
    load_model,
    load_motion,
    perform,
    play,
    quat,
    resample_by_time,
    save_bvh,
    save_model,
    train,
    windows,
)

__version__ = "0.1.0"

#: the public API: what `import workbench as wb` offers (docs/design.md)
__all__ = [
    "PAPER_ALONE",
    "ArrayError",
    "BankConfig",
    "blend_sequences",
    "CameraPuppeteer",
    "check_motion_fits",
    "ClockError",
    "COMMON_NAMES",
    "ConfigError",
    "ControlError",
    "Engine",
    "evaluate",
    "Event",
    "Exciter",
    "ExciterConfig",
    "ExportError",
    "find_roles",
    "forward_kinematics",
    "forward_kinematics_with_rotations",
    "FPS",
    "Frames",
    "hann_window",
    "HopNotch",
    "Instrument",
    "LatentIndex",
    "load_model",
    "load_motion",
    "ModalBank",
    "Model",
    "ModelConfig",
    "ModelFileError",
    "Motion",
    "MotionFileError",
    "NotInstalledError",
    "Orient",
    "perform",
    "play",
    "quat",
    "ReachTarget",
    "resample_by_time",
    "ROLES",
    "Roles",
    "save_bvh",
    "save_model",
    "Skeleton",
    "SkeletonError",
    "StillRunningError",
    "StreamBlender",
    "train",
    "TrainConfig",
    "TrainingError",
    "windows",
    "WorkbenchError",
]


def __getattr__(name):
    # the widgets load ipywidgets and anywidget: only when asked for, so the core and the command stay light
    if name == "Workbench":
        from .widgets import Workbench

        return Workbench
    if name == "AdversarialAutoencoder":  # the torch network, for training: PyTorch only when asked for
        from .core import AdversarialAutoencoder

        return AdversarialAutoencoder
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")
