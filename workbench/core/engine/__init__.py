"""The engine that keeps the dancer moving: its controls (`controls`), each step's maths on a window (`step`;
the grip reach's passage and hold from step to step in `grip`, its limb correction in `limb`), the latent
index of the reach (`index`), the live clock that steps it fifty times a second (`live_clock`), the device
threads' life cycle (`background`) and a tracked person's joint as a control (`camera`).

Above the model; nothing here knows of widgets, devices or the instrument.
"""

from .camera import CameraPuppeteer
from .engine import Engine, Frames

__all__ = ["CameraPuppeteer", "Engine", "Frames"]
