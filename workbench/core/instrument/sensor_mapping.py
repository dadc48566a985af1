"""The wearable set-up (docs/design.md §7): a sensor's orientation → a target on the instrument's cylinder.

The sensor points with its +X axis (turning it about its Z axis sweeps the azimuth; tilting it about
its Y axis, what the chip calls roll, the elevation). Its orientation (BNO055 frame: X forward, Y left,
Z up) is turned
into the workbench's world frame (+X the dancer's forward, +Y up, +Z its right), taken relative to the
orientation at "set zero" (which then points forward, level), and the pointing direction becomes
cylindrical coordinates: azimuth around the dancer → angle on the cylinder, elevation (−90° … +90°) →
height from the lowest ring to the highest. Discretised, the target is the nearest filter's centre;
continuous, it is that point on the cylinder itself. Targets are cm relative to the root.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ControlError
from ..quat import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate, quat_slerp_shortest
from .instrument import BankConfig

__all__ = ["SENSOR_TO_WORLD", "SensorMapping", "Aim"]

#: the sensor's axes in the world's: X stays forward, its Y (left) is world −Z, its Z (up) is world +Y
SENSOR_TO_WORLD = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), -np.pi / 2)


@dataclass(frozen=True)
class Aim:
    """Where the sensor points: ``azimuth``/``elevation`` (degrees), the nearest ``ring`` and ``filter``
    (index ``ring * per_ring + k``), and the ``target`` (x, y, z) cm relative to the root."""

    azimuth: float
    elevation: float
    ring: int
    filter: int
    target: tuple[float, float, float]


class SensorMapping:
    """Maps sensor quaternions (w, x, y, z) onto the filter grid of a `BankConfig`.

    ``smoothing`` in [0, 1): how much of the previous orientation each new reading keeps (SLERP).
    """

    def __init__(self, bank: BankConfig | None = None, discrete: bool = True, smoothing: float = 0.0):
        if not 0.0 <= smoothing < 1.0:
            raise ControlError(f"smoothing must be in [0, 1), got {smoothing!r}")
        self.bank = bank or BankConfig()
        self.discrete, self.smoothing = discrete, smoothing
        self._smoothed: np.ndarray | None = None
        self.set_zero((1.0, 0.0, 0.0, 0.0))

    def set_zero(self, quat) -> None:
        """Take ``quat`` as facing forward, level."""
        self.zero = np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat)
        # what `direction` turns each reading's pointing axis by: out of the zero orientation, into world
        # axes (SENSOR_TO_WORLD turns about the pointing axis itself, so once is enough), as a matrix made
        # here rather than three quaternion products a reading, 100 readings a second
        turn = quat_mul(SENSOR_TO_WORLD, quat_conj(self.zero))
        self._to_world = np.asarray(quat_rotate(np.broadcast_to(turn, (3, 4)), np.eye(3))).T
        self._smoothed = None

    def direction(self, quat) -> np.ndarray:
        """The unit pointing direction in world axes."""
        q = np.asarray(quat, dtype=np.float64)
        q = q / np.linalg.norm(q)
        if self.smoothing > 0 and self._smoothed is not None:
            q = quat_slerp_shortest(q, self._smoothed, self.smoothing)
        self._smoothed = q
        w, x, y, z = q
        pointing = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])  # q turns +X to this
        return self._to_world @ pointing

    def aim(self, quat) -> Aim:
        c = self.bank
        x, y, z = (float(v) for v in self.direction(quat))
        azimuth = math.atan2(z, x) % (2 * math.pi)  # 0 forward, rising toward the dancer's right (+Z)
        elevation = math.asin(min(1.0, max(-1.0, y)))
        share = elevation / math.pi + 0.5  # 0 straight down … 1 straight up
        ring = min(max(round(share * (c.rings - 1)), 0), c.rings - 1)
        k = round(azimuth / (2 * math.pi / c.per_ring)) % c.per_ring
        if self.discrete:
            angle, height = 2 * math.pi * k / c.per_ring, c.bottom_cm + ring * (c.top_cm - c.bottom_cm) / max(1, c.rings - 1)
        else:
            angle, height = azimuth, c.bottom_cm + share * (c.top_cm - c.bottom_cm)
        target = (c.radius_cm * math.cos(angle), height, c.radius_cm * math.sin(angle))
        return Aim(math.degrees(azimuth), math.degrees(elevation), ring, ring * c.per_ring + k, target)
