"""The headless core: motion data, skeletons, quaternions, forward kinematics, blending, the model.

Nothing here imports torch: training imports it when it runs (`training.train`, `network`, `fitting`).
"""

from .blend import HopNotch, StreamBlender, blend_sequences, hann_window
from .errors import (ClockError, ConfigError, ControlError, ExportError, ModelFileError, MotionFileError, NotInstalledError, SkeletonError,
                     StillRunningError, TrainingError, WorkbenchError)
from .fk import forward_kinematics, forward_kinematics_with_rotations
from .motion import FPS, Motion, load_motion, resample_by_time, save_bvh, windows
from .roles import COMMON_NAMES, ROLES, Roles, find_roles
from .skeleton import Skeleton
from .model import ModelConfig
from .model_file import Model, check_motion_fits, load_model, save_model
from .training import TrainConfig, evaluate, train
from .engine import Engine, Frames
from .perform import Orient, ReachTarget, perform
from .index import LatentIndex
from .instrument import BankConfig, Instrument, ModalBank, play
from .excitation import Event, Exciter, ExciterConfig


def __getattr__(name):
    # the torch network is for training: imported when asked for, so that playing needs no torch
    if name == "AdversarialAutoencoder":
        from .errors import require_torch

        require_torch("the torch network (AdversarialAutoencoder)")
        from .network import AdversarialAutoencoder

        return AdversarialAutoencoder
    raise AttributeError(f"module 'workbench.core' has no attribute {name!r}")
