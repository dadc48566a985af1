"""The digital instrument: the modal bank of coupled resonators around the dancer (`instrument`), the
excitation its joints make when they come close (`excitation`), and how a worn sensor's orientation
becomes a joint's (`sensor_mapping`).

Beside the engine, not above it: the instrument reads positions, whoever produced them.
"""

from .excitation import Event, Exciter, ExciterConfig
from .instrument import (
    PARAMETERS,
    REFERENCE_HEIGHT_CM,
    BankConfig,
    Instrument,
    ModalBank,
    Parameter,
    default_tuning,
    pcm16,
    play,
    reference_render,
    save_wav,
)

__all__ = [
    "BankConfig",
    "Instrument",
    "ModalBank",
    "PARAMETERS",
    "Parameter",
    "REFERENCE_HEIGHT_CM",
    "default_tuning",
    "pcm16",
    "play",
    "reference_render",
    "save_wav",
    "Event",
    "Exciter",
    "ExciterConfig",
]
