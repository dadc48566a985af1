"""The headless core: motion data, skeletons, quaternions, forward kinematics, blending."""

from .blend import StreamBlender, blend_sequences, hann_window
from .errors import MotionFileError, SkeletonError, WorkbenchError
from .fk import forward_kinematics, forward_kinematics_with_rotations
from .motion import FPS, Motion, load_motion, resample_by_time, save_bvh
from .skeleton import COMMON_NAMES, Skeleton
