"""What a setpoint model returns: a cone, or a rate constraint (MARMOTTES §3.1–§3.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import angle_between


@dataclass(frozen=True)
class GeometricSetpoint:
    """A geometric setpoint: at each epoch an inertial vector must lie on a satellite-frame cone.

    The inertial vector ``target_gcrf`` must lie on the cone of axis ``axis_body`` (satellite
    frame) and half-angle ``half_angle``.

    A plane constraint is the cone of half-angle π/2; it holds for the measured value and for
    its mirror (α and α + π for a dihedral angle). A dihedral setpoint therefore also gives its
    half-plane as a sector: the target's satellite image v must have v · sector_body ≥ 0 (the
    resolver cuts its θ domain with it, MARMOTTES §6.1.4, and re-measures its candidates).

    Attributes:
        target_gcrf: Unit vectors in GCRF, shape (N, 3).
        axis_body: Unit cone axes in the satellite frame, shape (N, 3).
        half_angle: Half-angles, radians, shape (N,), in ]0, π[ where ``valid``.
        valid: False where the setpoint is degenerate (a cone reduced to a line: half-angle 0
            or π, declination ±π/2) or the value is impossible (|x| > 1 for a Cartesian sensor).
        sector_body: Unit vectors (N, 3) of the half-space the target's image must lie in, or
            ``None`` for the whole cone.
    """

    target_gcrf: NDArray[np.float64]
    axis_body: NDArray[np.float64]
    half_angle: NDArray[np.float64]
    valid: NDArray[np.bool_]
    sector_body: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return int(self.half_angle.shape[0])

    def error(self, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """Angle of the target from the cone at the given attitudes, radians (signed: > 0 outside).

        This is MARMOTTES's error function (§7, eq. 18) for a geometric setpoint: the angle
        between the target seen in the satellite frame and the axis, minus the half-angle.
        """
        seen = body_from_gcrf.apply(self.target_gcrf)
        return angle_between(seen, self.axis_body) - self.half_angle


@dataclass(frozen=True)
class KinematicSetpoint:
    """A kinematic setpoint: ``Ω · axis_body = rate`` at each epoch.

    Ω is the mean rotation vector over the step (satellite frame, rad/s).

    Attributes:
        axis_body: Unit sensitive axes in the satellite frame, shape (N, 3).
        rate: Required rates about the axes, rad/s, shape (N,).
        valid: True everywhere for rate gyros; False where an integrating gyro's step is empty.
    """

    axis_body: NDArray[np.float64]
    rate: NDArray[np.float64]
    valid: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.rate.shape[0])

    def error(self, omega_body: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Ω · axis − rate`` at the given rotation vectors (N, 3), rad/s."""
        return np.einsum('ij,ij->i', omega_body, self.axis_body) - self.rate


__all__ = ['GeometricSetpoint', 'KinematicSetpoint']
