"""The headless core: motion data, skeletons, quaternions, forward kinematics, blending, the model."""

from .blend import StreamBlender, blend_sequences, hann_window
from .errors import (ClockError, ControlError, ExportError, ModelFileError, MotionFileError, SkeletonError, TrainingError,
                     WorkbenchError)
from .fk import forward_kinematics, forward_kinematics_with_rotations
from .motion import FPS, Motion, load_motion, resample_by_time, save_bvh, windows
from .roles import COMMON_NAMES, ROLES, Roles, find_roles
from .skeleton import Skeleton
from .model import AdversarialAutoencoder, ModelConfig
from .model_file import Model, check_motion_fits, load_model, save_model
from .training import TrainConfig, evaluate, train
from .engine import Engine, Frames
from .perform import Orient, ReachTarget, perform
from .index import LatentIndex
from .instrument import BankConfig, Instrument, ModalBank, play
from .excitation import Event, Exciter, ExciterConfig
