"""The headless core, in rooms by concept from the bottom up: the top (errors, quat, fk, problems), motion
data (`motion`), the model (`model`), the engine (`engine`) beside the instrument (`instrument`), offline
performances, sessions and recordings (`performance`), and training (`training`); each room imports only
from itself and the rooms below it (docs/design.md).

Nothing here imports torch: training imports it when it runs (`training.train`, `model.network`,
`training.fitting`).
"""

from .engine import CameraPuppeteer, Engine, Frames
from .engine.index import LatentIndex
from .errors import (
    ArrayError,
    ClockError,
    ConfigError,
    ControlError,
    ExportError,
    ModelFileError,
    MotionFileError,
    NotInstalledError,
    SkeletonError,
    StillRunningError,
    TrainingError,
    WorkbenchError,
)
from .fk import forward_kinematics, forward_kinematics_with_rotations
from .instrument import BankConfig, Event, Exciter, ExciterConfig, Instrument, ModalBank, play
from .model import Model, ModelConfig, check_motion_fits, load_model, save_model
from .motion import (
    COMMON_NAMES,
    FPS,
    ROLES,
    HopNotch,
    Motion,
    Roles,
    Skeleton,
    StreamBlender,
    blend_sequences,
    find_roles,
    hann_window,
    load_motion,
    resample_by_time,
    save_bvh,
    windows,
)
from .performance import PAPER_ALONE, Orient, ReachTarget, perform
from .training import TrainConfig, evaluate, train

__all__ = [
    "PAPER_ALONE",
    "ArrayError",
    "BankConfig",
    "CameraPuppeteer",
    "COMMON_NAMES",
    "ClockError",
    "ConfigError",
    "ControlError",
    "Engine",
    "Event",
    "Exciter",
    "ExciterConfig",
    "ExportError",
    "FPS",
    "Frames",
    "HopNotch",
    "Instrument",
    "LatentIndex",
    "ModalBank",
    "Model",
    "ModelConfig",
    "ModelFileError",
    "Motion",
    "MotionFileError",
    "NotInstalledError",
    "Orient",
    "ROLES",
    "ReachTarget",
    "Roles",
    "Skeleton",
    "SkeletonError",
    "StillRunningError",
    "StreamBlender",
    "TrainConfig",
    "TrainingError",
    "WorkbenchError",
    "blend_sequences",
    "check_motion_fits",
    "evaluate",
    "find_roles",
    "forward_kinematics",
    "forward_kinematics_with_rotations",
    "hann_window",
    "load_model",
    "load_motion",
    "perform",
    "play",
    "resample_by_time",
    "save_bvh",
    "save_model",
    "train",
    "windows",
    "AdversarialAutoencoder",
]


def __getattr__(name):
    # the torch network is for training: imported when asked for, so that playing needs no torch
    if name == "AdversarialAutoencoder":
        from .errors import require_torch

        require_torch("the torch network (AdversarialAutoencoder)")
        from .model.network import AdversarialAutoencoder

        return AdversarialAutoencoder
    raise AttributeError(f"module 'workbench.core' has no attribute {name!r}")
