"""The model: its configuration and its NumPy encode/decode (`codec`), a trained model as saved and loaded
(`trained`), and the torch network that training fits (`network`, imported only to train).

Above motion data, below the engine: playing a model needs no torch.
"""

from .codec import ModelConfig, WindowCodec, weight_shapes
from .trained import DEFAULT_MODEL, Model, check_motion_fits, load_model, save_model

__all__ = [
    "ModelConfig",
    "WindowCodec",
    "weight_shapes",
    "Model",
    "DEFAULT_MODEL",
    "check_motion_fits",
    "load_model",
    "save_model",
]
