"""Jupyter widgets over the engine and the instrument: thin views that observe the core and call it."""

from .app import Workbench
from .camera_panel import CameraPanel, CameraTracker
from .euler_sliders import EulerSliders
from .instrument_controls import InstrumentControls
from .iterations import IterationControls
from .joint_selector import JointSelector
from .own_dancer import OwnDancerPanel
from .playhead import PlayheadControls
from .reach_controls import ReachControls
from .record_panel import RecordPanel
from .sensor_panel import SensorPanel
from .sound import BrowserSound, rendered_audio
from .target_pad import TargetPad
from .view import DancerView

__all__ = [
    "BrowserSound",
    "CameraPanel",
    "CameraTracker",
    "DancerView",
    "EulerSliders",
    "InstrumentControls",
    "IterationControls",
    "JointSelector",
    "OwnDancerPanel",
    "PlayheadControls",
    "ReachControls",
    "RecordPanel",
    "SensorPanel",
    "TargetPad",
    "Workbench",
    "rendered_audio",
]
