"""Right-ascension and declination pseudo-sensors (MARMOTTES §8.3–§8.4).

They observe a satellite-fixed vector (an engine's thrust axis, given in the sensor frame) and
measure its right ascension or declination in the inertial frame. MARMOTTES uses the Veis
frame; marmotte measures in GCRF (the frame the scene is given in).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.scene import Scene
from sensors.sensor import Sensor, tile
from sensors.setpoints import GeometricSetpoint


@dataclass(frozen=True)
class RightAscensionSensor(Sensor):
    """Right ascension of ``observed`` (sensor frame), radians in (−π, π]."""

    observed: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """α = atan2(o_y, o_x) with o the observed vector in GCRF."""
        o = body_from_gcrf.inv().apply(self.to_body(self.observed))
        return np.arctan2(o[..., 1], o[..., 0])

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """The GCRF normal (sin α, −cos α, 0) of the α half-plane lies on the plane cone ⊥ observed."""
        a = np.atleast_1d(np.asarray(value, dtype=np.float64))
        target = np.column_stack([np.sin(a), -np.cos(a), np.zeros_like(a)])
        axis = tile(self.to_body(self.observed), a.size)
        return GeometricSetpoint(target, axis, np.full(a.size, np.pi / 2), np.isfinite(a))


@dataclass(frozen=True)
class DeclinationSensor(Sensor):
    """Declination of ``observed`` (sensor frame), radians in [−π/2, π/2]."""

    observed: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """δ = arcsin(o_z)."""
        o = body_from_gcrf.inv().apply(self.to_body(self.observed))
        return np.arcsin(np.clip(o[..., 2], -1.0, 1.0))

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """GCRF +z lies on the cone of axis ``observed`` and half-angle π/2 − δ.

        δ = ±π/2 is degenerate (the cone shrinks to a line): ``valid`` is False there.
        """
        d = np.atleast_1d(np.asarray(value, dtype=np.float64))
        half = np.pi / 2 - d
        valid = (np.abs(d) < np.pi / 2 - 1e-12) & np.isfinite(d)
        target = np.tile([0.0, 0.0, 1.0], (d.size, 1))
        return GeometricSetpoint(target, tile(self.to_body(self.observed), d.size), half, valid)


__all__ = ['DeclinationSensor', 'RightAscensionSensor']
