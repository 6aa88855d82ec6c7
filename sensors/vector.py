"""Vector, plane-vector (elevation) and Cartesian sensors (MARMOTTES §8.6–§8.8).

A vector sensor measures the angle α between the direction of its target (seen in the
satellite frame) and a reference axis given in the sensor frame: a Sun aspect angle about a
spin axis, or, with a magnetic-field target, the angle a magnetometer axis makes with B.
Elevation = π/2 − α; Cartesian = cos α (dimensionless: the target's projection on the axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import angle_between
from sensors.scene import Scene
from sensors.sensor import Sensor, tile
from sensors.setpoints import GeometricSetpoint
from sensors.targets import SunTarget, Target


@dataclass(frozen=True)
class VectorSensor(Sensor):
    """Angle between the target direction and ``reference`` (sensor frame), radians in [0, π]."""

    setpoint_is_exact: ClassVar[bool] = True

    reference: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    target: Target = field(default_factory=SunTarget)

    def target_body(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """The target's unit direction in the satellite frame, (N, 3)."""
        return body_from_gcrf.apply(self.target.direction_gcrf(scene))

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """α = angle(v, reference) with v the target in the satellite frame."""
        return angle_between(self.target_body(scene, body_from_gcrf), self.to_body(self.reference))

    def _cone(self, alpha: NDArray[np.float64], scene: Scene) -> GeometricSetpoint:
        target = self.target.direction_gcrf(scene)
        axis = tile(self.to_body(self.reference), len(scene))
        valid = (alpha > 1e-12) & (alpha < np.pi - 1e-12)
        return GeometricSetpoint(target, axis, alpha, valid)

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """The target lies on the cone (reference, α); α = 0 or π is degenerate."""
        return self._cone(
            np.broadcast_to(np.asarray(value, dtype=np.float64), (len(scene),)).copy(), scene
        )


@dataclass(frozen=True)
class ElevationSensor(VectorSensor):
    """Elevation of the target above the plane normal to ``reference``: π/2 − α."""

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:  # noqa: D102
        return np.pi / 2 - super().measure(scene, body_from_gcrf)

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:  # noqa: D102
        return super().setpoint(np.pi / 2 - np.asarray(value, dtype=np.float64), scene)


@dataclass(frozen=True)
class CartesianSensor(VectorSensor):
    """Projection of the target's unit direction on ``reference``: cos α (dimensionless)."""

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:  # noqa: D102
        v = self.target_body(scene, body_from_gcrf)
        return v @ self.to_body(self.reference)

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """Cone of half-angle arccos x; |x| ≥ 1 is invalid."""
        x = np.broadcast_to(np.asarray(value, dtype=np.float64), (len(scene),))
        sp = super().setpoint(np.arccos(np.clip(x, -1.0, 1.0)), scene)
        return GeometricSetpoint(
            sp.target_gcrf, sp.axis_body, sp.half_angle, sp.valid & (np.abs(x) < 1.0)
        )


__all__ = ['CartesianSensor', 'ElevationSensor', 'VectorSensor']
