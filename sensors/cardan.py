"""Cardan sensors (MARMOTTES §8.15, annex I): one of three successive rotations from a base frame.

The matrix ``M`` (sensor coordinates from base coordinates, ``u_sensor = M u_base``) is the
product ``M = R3(a3) R2(a2) R1(a1)`` of frame (passive) rotations about the axes named by the
order, each about the new axis. Roll φ is about +X, pitch θ about +Y, yaw ψ about +Z (table 4).
``M`` is unchanged by (a1, a2, a3) → (π + a1, π − a2, π + a3), so the middle angle is kept in
[−π/2, π/2] and read from its sine; the other two come from atan2 and lie in (−π, π]. At
a2 = ±π/2 (gimbal lock) the first and last angles are indeterminate.

Setpoints (annex I cones): the middle angle gives a proper cone (half-angle π/2 − a2); the
first and last give planes. Base-frame axes X_in, Y_in, Z_in are GCRF vectors; the sensor's
X_cap, Y_cap, Z_cap are satellite-frame vectors.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.frames import CardanBase, base_from_gcrf
from sensors.scene import Scene
from sensors.sensor import Sensor
from sensors.setpoints import GeometricSetpoint


class CardanOrder(Enum):
    """Rotation orders, initials in order of application (R roll/X, P pitch/Y, Y yaw/Z)."""

    YRP = 'YRP'  # yaw ψ, roll φ, pitch θ   (annex I.1)
    YPR = 'YPR'  # yaw, pitch, roll          (I.2)
    RYP = 'RYP'  # roll, yaw, pitch          (I.3)
    RPY = 'RPY'  # roll, pitch, yaw          (I.4)
    PYR = 'PYR'  # pitch, yaw, roll          (I.5)
    PRY = 'PRY'  # pitch, roll, yaw          (I.6)

    @property
    def scipy_sequence(self) -> str:
        """The intrinsic scipy sequence whose angles are (a1, a2, a3) of ``base_from_sensor``."""
        return ''.join({'R': 'X', 'P': 'Y', 'Y': 'Z'}[c] for c in self.value)


class CardanAngle(Enum):
    """Which rotation a Cardan sensor reads."""

    ROLL = 'roll'
    PITCH = 'pitch'
    YAW = 'yaw'


_LETTER = {CardanAngle.ROLL: 'R', CardanAngle.PITCH: 'P', CardanAngle.YAW: 'Y'}


def _passive(letter: str, a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Frame-rotation matrices R_X, R_Y, R_Z of annex I, (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((a.size, 3, 3))
    i, j = {'X': (1, 2), 'Y': (2, 0), 'Z': (0, 1)}[letter]
    k = 3 - i - j
    m[:, k, k] = 1.0
    m[:, i, i] = c
    m[:, j, j] = c
    m[:, i, j] = s
    m[:, j, i] = -s
    return m


def _first_angle(letter: str, r1: NDArray[np.float64]) -> NDArray[np.float64]:
    i, j = {'X': (1, 2), 'Y': (2, 0), 'Z': (0, 1)}[letter]
    return np.arctan2(r1[:, i, j], r1[:, i, i])


def cardan_angles(
    m: NDArray[np.float64], order: CardanOrder, *, warn_gimbal_lock: bool = True
) -> NDArray[np.float64]:
    """(a1, a2, a3) of each sensor-from-base matrix (N, 3, 3), in order of application, radians.

    Transcribes annex I.1–I.6 (1-based ``Mij`` there is ``m[:, i-1, j-1]`` here). At gimbal
    lock (the middle angle's cosine below 1e-10) only a combination of the outer angles is
    defined; as scipy does, the last angle is then set to 0 and the first one carries the whole
    rotation, with a warning unless ``warn_gimbal_lock`` is False.
    """
    y1, x1, sin_mid, y3, x3 = _annex_i_terms(m, order)
    # The middle angle from its sine, as annex I says, but through atan2 with the cosine the
    # first angle's terms give (same value, full precision near ±π/2).
    cos_mid = np.hypot(y1, x1)
    angles = np.column_stack([np.arctan2(y1, x1), np.arctan2(sin_mid, cos_mid), np.arctan2(y3, x3)])
    locked = cos_mid < 1e-10
    if locked.any():
        if warn_gimbal_lock:
            warnings.warn(
                f'{int(locked.sum())} Cardan {order.value} attitudes at gimbal lock: last angle set to 0',
                UserWarning,
                stacklevel=2,
            )
        seq = order.scipy_sequence
        mid = _passive(seq[1], angles[locked, 1])
        r1 = np.transpose(mid, (0, 2, 1)) @ m[locked]
        angles[locked, 0] = _first_angle(seq[0], r1)
        angles[locked, 2] = 0.0
    return angles


def _annex_i_terms(m: NDArray[np.float64], order: CardanOrder) -> tuple[NDArray[np.float64], ...]:
    """(y1, x1, sin a2, y3, x3): a1 = atan2(y1, x1), a3 = atan2(y3, x3), per annex I."""

    def e(i: int, j: int) -> NDArray[np.float64]:
        return m[:, i - 1, j - 1]

    if order is CardanOrder.YRP:  # ψ = atan2(−M21, M22), φ = asin(M23), θ = atan2(−M13, M33)
        return -e(2, 1), e(2, 2), e(2, 3), -e(1, 3), e(3, 3)
    if order is CardanOrder.YPR:  # ψ = atan2(M12, M11), θ = −asin(M13), φ = atan2(M23, M33)
        return e(1, 2), e(1, 1), -e(1, 3), e(2, 3), e(3, 3)
    if order is CardanOrder.RYP:  # φ = atan2(M23, M22), ψ = −asin(M21), θ = atan2(M31, M11)
        return e(2, 3), e(2, 2), -e(2, 1), e(3, 1), e(1, 1)
    if order is CardanOrder.RPY:  # φ = atan2(−M32, M33), θ = asin(M31), ψ = atan2(−M21, M11)
        return -e(3, 2), e(3, 3), e(3, 1), -e(2, 1), e(1, 1)
    if order is CardanOrder.PYR:  # θ = atan2(−M13, M11), ψ = asin(M12), φ = atan2(−M32, M22)
        return -e(1, 3), e(1, 1), e(1, 2), -e(3, 2), e(2, 2)
    # PRY: θ = atan2(M31, M33), φ = −asin(M32), ψ = atan2(M12, M22)
    return e(3, 1), e(3, 3), -e(3, 2), e(1, 2), e(2, 2)


def _cone(
    order: CardanOrder,
    position: int,
    a: NDArray[np.float64],
    xin: NDArray[np.float64],
    yin: NDArray[np.float64],
    zin: NDArray[np.float64],
    xc: NDArray[np.float64],
    yc: NDArray[np.float64],
    zc: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(target_gcrf, axis_body, half_angle) of annex I's cone for angle ``position`` (0, 1, 2)."""
    c = np.cos(a)[:, None]
    s = np.sin(a)[:, None]
    half_plane = np.full(a.shape, np.pi / 2)
    table = {
        CardanOrder.YRP: [
            (c * xin + s * yin, yc, half_plane),
            (zin, yc, np.pi / 2 - a),
            (zin, c * xc + s * zc, half_plane),
        ],
        CardanOrder.YPR: [
            (-s * xin + c * yin, xc, half_plane),
            (zin, -xc, np.pi / 2 - a),
            (zin, c * yc - s * zc, half_plane),
        ],
        CardanOrder.RYP: [
            (-s * yin + c * zin, yc, half_plane),
            (xin, -yc, np.pi / 2 - a),
            (xin, c * zc - s * xc, half_plane),
        ],
        CardanOrder.RPY: [
            (c * yin + s * zin, zc, half_plane),
            (xin, zc, np.pi / 2 - a),
            (xin, c * yc + s * xc, half_plane),
        ],
        CardanOrder.PYR: [
            (s * xin + c * zin, xc, half_plane),
            (-yin, -xc, np.pi / 2 - a),
            (-yin, c * zc + s * yc, half_plane),
        ],
        # The last cone of I.6 is cut off in the source; this one is the notes' inference,
        # checked by the on-its-own-cone tests.
        CardanOrder.PRY: [
            (c * xin - s * zin, zc, half_plane),
            (-yin, zc, np.pi / 2 - a),
            (-yin, c * xc - s * yc, half_plane),
        ],
    }
    target, axis, half = table[order][position]
    n = a.shape[0]
    return np.broadcast_to(target, (n, 3)).copy(), np.broadcast_to(axis, (n, 3)).copy(), half


@dataclass(frozen=True)
class CardanSensor(Sensor):
    """Reads one Cardan angle of the sensor frame relative to a base frame.

    Attributes:
        order: Rotation order.
        angle: Which rotation (roll, pitch or yaw) the sensor reads.
        base: Base frame the angles start from.
    """

    order: CardanOrder = CardanOrder.YRP
    angle: CardanAngle = CardanAngle.ROLL
    base: CardanBase = CardanBase.GEOCENTRIC
    user_base_from_gcrf: Rotation | None = field(default=None)

    @property
    def position(self) -> int:
        """Index of the sensor's angle in the order (1 is the middle, restricted one)."""
        return self.order.value.index(_LETTER[self.angle])

    def _base_from_gcrf(self, scene: Scene) -> Rotation:
        if self.user_base_from_gcrf is not None:
            return self.user_base_from_gcrf
        return base_from_gcrf(self.base, scene.r_gcrf, scene.v_gcrf)

    def sensor_from_base(self, scene: Scene, body_from_gcrf: Rotation) -> Rotation:
        """``M`` as a rotation at each epoch."""
        return self.mounting.inv() * body_from_gcrf * self._base_from_gcrf(scene).inv()

    def angles(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """All three angles (a1, a2, a3) in order of application, (N, 3), radians."""
        m = self.sensor_from_base(scene, body_from_gcrf).as_matrix().reshape(-1, 3, 3)
        return cardan_angles(m, self.order)

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:  # noqa: D102
        return self.angles(scene, body_from_gcrf)[:, self.position]

    def setpoint(self, value: ArrayLike, scene: Scene) -> GeometricSetpoint:
        """Annex I's cone for this angle; the middle angle at ±π/2 is degenerate."""
        n = len(scene)
        a = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)).copy()
        gcrf_from_base = self._base_from_gcrf(scene).inv()
        eye = np.eye(3)
        xin, yin, zin = (np.broadcast_to(gcrf_from_base.apply(eye[i]), (n, 3)) for i in range(3))
        xc, yc, zc = (self.to_body(eye[i]) for i in range(3))
        target, axis, half = _cone(self.order, self.position, a, xin, yin, zin, xc, yc, zc)
        valid = np.isfinite(a)
        if self.position == 1:
            valid &= np.abs(a) < np.pi / 2 - 1e-12
        return GeometricSetpoint(target, axis, half, valid)


__all__ = ['CardanAngle', 'CardanOrder', 'CardanSensor', 'cardan_angles']
