"""Motion data: skeletons and their roles, clips read from BVH and DeepMimic files, resampled and written
back, overlapping windows blended into one stream, and stick-figure drawings of them.

Below the model and the engine: it imports only the core's top (errors, quat, fk).
"""

from .blend import HopNotch, StreamBlender, blend_sequences, hann_window
from .motion import FPS, Motion, load_motion, resample_by_time, save_bvh, windows
from .roles import COMMON_NAMES, ROLES, Roles, find_roles
from .skeleton import Skeleton

__all__ = [
    "FPS",
    "Motion",
    "load_motion",
    "resample_by_time",
    "save_bvh",
    "windows",
    "Skeleton",
    "Roles",
    "ROLES",
    "COMMON_NAMES",
    "find_roles",
    "HopNotch",
    "StreamBlender",
    "blend_sequences",
    "hann_window",
]
