"""A performance: an engine played headless under controls and measured (`perform`), a session's
controls written and replayed (`session`), and a live take recorded to BVH and WAV as it plays
(`recording`).

Above the engine and the instrument, below training (whose alignment measure plays the model).
"""

from .perform import PAPER_ALONE, Orient, ReachTarget, perform

__all__ = ["PAPER_ALONE", "Orient", "ReachTarget", "perform"]
