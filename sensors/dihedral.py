"""Dihedral sensors (MARMOTTES §8.9): a sun sensor's angle about a sensitive axis.

The sensor measures the angle from a reference half-plane, bounded by the sensitive axis and
containing ``zero_reference``, to the half-plane bounded by the axis and containing the
target. The angle is in (−π, π], positive turning about the sensitive axis by the right-hand
rule. With unit ``normal0 = (s ∧ r0)/|s ∧ r0|`` and ``in0 = normal0 ∧ s`` (the unit component of
r0 normal to s), the value is ``atan2(v·normal0, v·in0)`` for the target v in the satellite
frame (erratum of the notes: the source divides by |s ∧ r0|², which only rescales both).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.errors import FrameError
from sensors.scene import Scene
from sensors.sensor import Sensor
from sensors.setpoints import GeometricSetpoint
from sensors.targets import SunTarget, Target


@dataclass(frozen=True)
class DihedralSensor(Sensor):
    """Dihedral angle of the target about ``sensitive`` from ``zero_reference`` (sensor frame)."""

    setpoint_is_exact: ClassVar[bool] = True

    sensitive: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    zero_reference: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    target: Target = field(default_factory=SunTarget)

    def __post_init__(self) -> None:
        s = np.asarray(self.sensitive, dtype=np.float64)
        r = np.asarray(self.zero_reference, dtype=np.float64)
        if np.linalg.norm(np.cross(s, r)) < 1e-9 * np.linalg.norm(s) * np.linalg.norm(r):
            msg = f'{self.name}: expected a zero reference not aligned with the sensitive axis, found {r.tolist()} ∥ {s.tolist()}'
            raise FrameError(msg)

    def plane_axes_body(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(sensitive, normal0, in0) unit vectors in the satellite frame."""
        s = self.to_body(self.sensitive)
        s = s / np.linalg.norm(s)
        n0 = np.cross(s, self.to_body(self.zero_reference))
        n0 /= np.linalg.norm(n0)
        return s, n0, np.cross(n0, s)

    def target_body(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """The target's unit direction in the satellite frame, (N, 3)."""
        return body_from_gcrf.apply(self.target.direction_gcrf(scene))

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """α = atan2(v·normal0, v·in0)."""
        _, n0, d0 = self.plane_axes_body()
        v = self.target_body(scene, body_from_gcrf)
        return np.arctan2(v @ n0, v @ d0)

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """The target lies in the plane normal to cos α·normal0 − sin α·in0 (a π/2 cone).

        The plane also holds α + π; the half-plane of α is the sector v · (cos α·in0 +
        sin α·normal0) ≥ 0.
        """
        n = len(scene)
        a = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,))
        _, n0, d0 = self.plane_axes_body()
        axis = np.cos(a)[:, None] * n0 - np.sin(a)[:, None] * d0
        sector = np.cos(a)[:, None] * d0 + np.sin(a)[:, None] * n0
        return GeometricSetpoint(
            self.target.direction_gcrf(scene), axis, np.full(n, np.pi / 2), np.isfinite(a), sector
        )


__all__ = ['DihedralSensor']
