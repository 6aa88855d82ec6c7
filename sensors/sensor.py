"""What every sensor shares: name, mounting, precision, calibration, field of view.

A sensor measures one scalar (MARMOTTES §8: one sensor = one measurement; a two-axis sun
sensor is two sensors). Vectors that define a sensor (reference axes, sensitive axes, the
observed vector, fields of view) are given **in the sensor frame**; ``body_from_sensor`` takes
them to the satellite frame. Its columns are the satellite-frame coordinates of the sensor's
i, j, k axes, the natural way to enter a mounting.

Measurement models are vectorized over epochs: ``measure(scene, body_from_gcrf)`` takes a
``Scene`` of N epochs and a ``Rotation`` of N attitudes and returns (N,) values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import Field, WholeSphere
from sensors.errors import FrameError
from sensors.scene import Scene
from sensors.setpoints import GeometricSetpoint, KinematicSetpoint


class SensorKind(Enum):
    """How a sensor's value constrains the attitude."""

    GEOMETRIC = 'geometric'
    KINEMATIC = 'kinematic'
    MEASUREMENT_ONLY = 'measurement_only'


def mounting_from_axes(
    i_body: ArrayLike, j_body: ArrayLike, k_body: ArrayLike | None = None, *, tol: float = 1e-6
) -> Rotation:
    """``body_from_sensor`` from the satellite-frame coordinates of the sensor axes.

    Raises:
        FrameError: If the axes are not orthonormal and right-handed within ``tol``.
    """
    i = np.asarray(i_body, dtype=np.float64)
    j = np.asarray(j_body, dtype=np.float64)
    k = np.cross(i, j) if k_body is None else np.asarray(k_body, dtype=np.float64)
    m = np.column_stack([i, j, k])
    if np.abs(m.T @ m - np.eye(3)).max() > tol or np.linalg.det(m) < 0:
        msg = (
            f'sensor mounting: expected orthonormal right-handed axes, found columns {m.T.tolist()}'
        )
        raise FrameError(msg)
    return Rotation.from_matrix(m)


@dataclass(frozen=True)
class Sensor:
    """Common data of every sensor (immutable).

    Attributes:
        name: The sensor's name.
        body_from_sensor: Mounting rotation (identity: sensor frame = satellite frame).
        precision: Accuracy in measurement units (rad for angles); the resolver's
            convergence threshold is a tenth of it.
        calibration_axis: Axis (sensor frame) of an extra setting rotation ("calage", e.g. a
            sun sensor's summer or winter setting), applied after the mounting.
        calibration_angle: Angle of that rotation, radians.
        field_of_view: Zone (sensor frame) where the target must lie to be seen.
        sun_inhibition: Zone (sensor frame) the Sun must stay out of (``None``: none); an
            eclipsed Sun does not inhibit.
        moon_inhibition: Zone the Moon must stay out of.
        earth_inhibition: Zone the central body's disc must stay out of (a star tracker's
            Earth exclusion): inhibited when the disc meets the zone.
        moon_phase_threshold_rad: The Moon inhibits only when the Sun–spacecraft–Moon angle is
            below this (MARMOTTES §8.10: 0 never, π always).
    """

    #: True when the attitudes that read a value are exactly those putting the target on the
    #: setpoint's cone and, when the setpoint has one, in its sector (a vector sensor's angle
    #: is its cone's residual; a dihedral's is its plane and half-plane), so a resolver may
    #: check the cone and sector instead of re-measuring; False when the cone is only a
    #: necessary condition (a Cardan plane, a right ascension).
    setpoint_is_exact: ClassVar[bool] = False

    name: str
    body_from_sensor: Rotation = field(default_factory=Rotation.identity)
    precision: float = 1e-4
    calibration_axis: NDArray[np.float64] | None = None
    calibration_angle: float = 0.0
    field_of_view: Field = field(default_factory=WholeSphere)
    sun_inhibition: Field | None = None
    moon_inhibition: Field | None = None
    earth_inhibition: Field | None = None
    moon_phase_threshold_rad: float = np.pi

    kind = SensorKind.GEOMETRIC

    @property
    def threshold(self) -> float:
        """Convergence threshold of the resolver: precision / 10 (MARMOTTES §8.1)."""
        return self.precision / 10.0

    @property
    def mounting(self) -> Rotation:
        """``body_from_sensor`` including the calibration rotation."""
        if self.calibration_axis is None or self.calibration_angle == 0.0:
            return self.body_from_sensor
        axis = np.asarray(self.calibration_axis, dtype=np.float64)
        return self.body_from_sensor * Rotation.from_rotvec(
            axis / np.linalg.norm(axis) * self.calibration_angle
        )

    def to_body(self, v_sensor: ArrayLike) -> NDArray[np.float64]:
        """A sensor-frame vector in the satellite frame."""
        return self.mounting.apply(np.asarray(v_sensor, dtype=np.float64))

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """The value the sensor reads at each epoch, (N,)."""
        raise NotImplementedError

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint | KinematicSetpoint:
        """The constraint a value puts on the attitude (geometric and kinematic sensors)."""
        msg = (
            f'{self.name}: a {type(self).__name__} is for measurement only; it cannot be a setpoint'
        )
        raise TypeError(msg)


def tile(v: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """A (3,) vector repeated for n epochs, (n, 3); an (n, 3) array unchanged."""
    v = np.asarray(v, dtype=np.float64)
    return np.broadcast_to(v, (n, 3)).copy() if v.ndim == 1 else v


__all__ = ['Sensor', 'SensorKind', 'mounting_from_axes', 'tile']
