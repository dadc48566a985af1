"""Training a model: its settings (`config`) and validation split (`validation`), both torch-free; the
whole run (`training.train`); the torch loop (`fitting`, imported only to train) and training in another
process that a page can follow (`process`).

The top of the core: training plays what it trained to measure its alignment (`performance`).
"""

from .config import TrainConfig, duration_in_words
from .training import train
from .validation import evaluate, split_by_time

__all__ = ["TrainConfig", "duration_in_words", "evaluate", "split_by_time", "train"]
