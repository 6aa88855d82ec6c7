"""What the attitude filter can measure, and each measurement's model in its error coordinates.

The filter's error state is δx = [δθ, δb] with R_true = (I − [δθ]×) R̂ for the attitude
``body_from_ref`` (``reconstruct.attitude_filter``). Each kind of measurement gives, at the
estimate, its innovation y (measured − predicted), its Jacobian H = ∂y/∂δx (m × 6) and its noise
covariance (m × m):

- ``VectorMeasurements`` (m = 3): a unit direction in body axes of a reference direction r.
  h = R̂ r, H = [[h]×, 0], noise σ² I.
- ``QuaternionMeasurements`` (m = 3): a measured ``body_from_ref`` q_m (a star tracker's
  quaternion turned into body axes, or a three-setpoint solution). With q_m = exp(−y) ⊗ q̂ the
  innovation is y = −rotvec(q_m ⊗ q̂⁻¹), H = [I, 0], and the noise a full 3 × 3 covariance
  of the rotation vector in body axes, per reading or constant: a star tracker is several
  times less precise about its boresight than across it.
- ``DihedralPairMeasurements`` (m = 2): the two angles of a two-axis sun sensor or of an Earth
  sensor's roll and pitch (``sensors.dihedral``): α = atan2(u·n₀, u·d₀) for u = R̂ r, so
  ∂α/∂u = ((u·d₀) n₀ − (u·n₀) d₀) / ((u·d₀)² + (u·n₀)²) and, as δu = [u]× δθ,
  H_α = (∂α/∂u)ᵀ [u]×. The angles enter as they are measured, with their own σ: no
  conversion to a direction and no sensitivity inflation (the filter sees the geometry).

``pack`` lays every kind out in the arrays the compiled loop reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sensors.quaternions import compose_xyzw, rotvec_from_xyzw

if TYPE_CHECKING:
    from sensors.dihedral_pair import DihedralPair

KIND_VECTOR = 0
KIND_QUATERNION = 1
KIND_DIHEDRAL_PAIR = 2

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class VectorMeasurements:
    """A vector sensor's readings over the pass.

    Attributes:
        name: Sensor name.
        reference: Reference direction(s) in the reference frame, (3,) or (N, 3), unit.
        body: Measured directions in body axes, (N, 3) (normalized here; NaN rows: no reading).
        sigma: 1σ of each component of the unit vector (≈ angle noise, rad): one for every
            reading, or (N,) per reading (an adaptive noise, ``reconstruct.imu_orientation``).
        disturbance_threshold: Optional: readings whose norm departs from the median by more
            than this fraction are flagged as disturbed and not used (a magnetometer near
            iron, an accelerometer under linear acceleration).
        heading_only: Let the sensor correct only the rotation about ``vertical`` (a
            magnetometer: its errors then cannot tilt the estimate; the vertical comes from
            the accelerometer).
        vertical: The reference frame's vertical, for ``heading_only``.
        disturbed: Optional (N,) mask of readings the caller found disturbed (kept in the
            record as disturbed, not used).
    """

    name: str
    reference: NDArray[np.float64]
    body: NDArray[np.float64]
    sigma: float | NDArray[np.float64]
    disturbance_threshold: float | None = None
    heading_only: bool = False
    vertical: tuple[float, float, float] = (0.0, 0.0, 1.0)
    disturbed: NDArray[np.bool_] | None = None


@dataclass(frozen=True)
class QuaternionMeasurements:
    """Measured attitudes ``body_from_ref`` with the covariance of their error.

    Attributes:
        name: Sensor name.
        body_from_ref: Quaternions, scalar last, (N, 4) (NaN rows: no reading; either sign).
        covariance: Covariance of the measurement's rotation-vector error in body axes, rad²:
            (3, 3) for every reading or (N, 3, 3) per reading.
    """

    name: str
    body_from_ref: NDArray[np.float64]
    covariance: NDArray[np.float64]


@dataclass(frozen=True)
class DihedralPairMeasurements:
    """The two angles of a pair of dihedral sensors on one target (``sensors.dihedral_pair``).

    Attributes:
        name: Sensor name.
        pair: The two dihedral sensors (their planes in body axes).
        reference: The target's unit direction in the reference frame, (3,) or (N, 3).
        angles: Measured angles, rad (N, 2) (NaN rows: no reading).
        sigma: 1σ of each angle, rad.
    """

    name: str
    pair: DihedralPair
    reference: NDArray[np.float64]
    angles: NDArray[np.float64]
    sigma: float


Measurement = VectorMeasurements | QuaternionMeasurements | DihedralPairMeasurements


def skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """[v]×, (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Matrix of a scalar-last quaternion (active, as scipy's ``as_matrix``)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def wrap_angle(a: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """An angle brought into [−π, π)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def pair_planes(pair: DihedralPair) -> NDArray[np.float64]:
    """(d₀, n₀) of both sensors of a pair, body axes, (4, 3): d₀ₐ, n₀ₐ, d₀ᵦ, n₀ᵦ."""
    rows = []
    for sensor in (pair.first, pair.second):
        _, n0, d0 = sensor.plane_axes_body()
        rows += [d0, n0]
    return np.array(rows, dtype=np.float64)


def vector_model(q, reference, z, vertical=None):
    """(innovation (3,), H (3, 6)) of a unit-vector reading ``z``; see the module."""
    h = rotation_matrix(q) @ reference
    hm = np.zeros((3, 6))
    hm[:, :3] = skew(h)
    if vertical is not None:  # heading only: the rotation about the vertical, in body axes
        v = rotation_matrix(q) @ vertical
        hm[:, :3] = hm[:, :3] @ np.outer(v, v)
    return z - h, hm


def quaternion_model(q, z):
    """(innovation (3,), H (3, 6)) of a measured ``body_from_ref`` ``z``; see the module."""
    y = -rotvec_from_xyzw(compose_xyzw(z, q * _CONJ))
    hm = np.zeros((3, 6))
    hm[:, :3] = np.eye(3)
    return y, hm


def dihedral_pair_model(q, reference, planes, z):
    """(innovation (2,), H (2, 6)) of a pair's two angles ``z``; ``planes`` from ``pair_planes``."""
    u = rotation_matrix(q) @ reference
    y = np.empty(2)
    hm = np.zeros((2, 6))
    for j in range(2):
        d0, n0 = planes[2 * j], planes[2 * j + 1]
        c, s = u @ d0, u @ n0
        y[j] = wrap_angle(z[j] - np.arctan2(s, c))
        grad = (c * n0 - s * d0) / (c * c + s * s)
        hm[j, :3] = grad @ skew(u)
    return y, hm


@dataclass(frozen=True)
class PackedMeasurements:
    """Every sensor's readings in the compiled loop's layout (S sensors, N epochs).

    Attributes:
        kind: KIND_* per sensor, (S,).
        z: Readings, (S, N, 4): vector (3), quaternion (4, one hemisphere not required),
            angles (2); unused components 0.
        reference: Reference directions, (S, N, 3) (unused for quaternions).
        covariance: Noise covariance, (S, N, 3, 3); the leading m × m block is used.
        planes: Dihedral planes (``pair_planes``), (S, 4, 3) (zero for other kinds).
        usable: −1 no reading, 0 a reading, 2 disturbed (not used), (S, N) int8.
        heading_only: Per sensor, (S,).
        vertical: The heading-only sensors' vertical, (3,).
        dimension: m per sensor, (S,).
    """

    kind: NDArray[np.int64]
    z: NDArray[np.float64]
    reference: NDArray[np.float64]
    covariance: NDArray[np.float64]
    planes: NDArray[np.float64]
    usable: NDArray[np.int8]
    heading_only: NDArray[np.bool_]
    vertical: NDArray[np.float64]
    dimension: NDArray[np.int64]


def _references(reference, n: int) -> NDArray[np.float64]:
    ref = np.array(np.broadcast_to(np.asarray(reference, float), (n, 3)))
    return ref / np.linalg.norm(ref, axis=1, keepdims=True)


def _normalized(name: str, rows, n: int, what: str):
    """Rows (N, 3 or 4) divided by their norms, the norms, and which rows are readings."""
    a = np.asarray(rows, float)
    width = 4 if what == 'quaternions' else 3
    if a.shape != (n, width):
        msg = f'{name}: expected {what} of shape ({n}, {width}), found {a.shape}'
        raise ValueError(msg)
    norm = np.linalg.norm(a, axis=1)
    have = np.isfinite(norm) & (norm > 0)
    with np.errstate(invalid='ignore', divide='ignore'):
        return a / norm[:, None], norm, have


def pack(measurements: list[Measurement], n: int) -> PackedMeasurements:
    """Lay the measurements out for ``mekf_kernel.mekf_segment`` over ``n`` epochs."""
    ns = len(measurements)
    kind = np.zeros(ns, dtype=np.int64)
    dim = np.zeros(ns, dtype=np.int64)
    z = np.zeros((ns, n, 4))
    ref = np.zeros((ns, n, 3))
    ref[:, :, 0] = 1.0
    cov = np.zeros((ns, n, 3, 3))
    planes = np.zeros((ns, 4, 3))
    usable = np.full((ns, n), -1, dtype=np.int8)
    heading = np.zeros(ns, dtype=np.bool_)
    vertical = np.array([0.0, 0.0, 1.0])
    for i, m in enumerate(measurements):
        if isinstance(m, VectorMeasurements):
            unit, norm, have = _normalized(m.name, m.body, n, 'body directions')
            z[i, have, :3] = unit[have]
            ref[i] = _references(m.reference, n)
            sigma = np.broadcast_to(np.asarray(m.sigma, dtype=np.float64), (n,))
            cov[i, :, :3, :3] = np.eye(3) * (sigma**2)[:, None, None]
            usable[i, have] = 0
            if m.disturbance_threshold is not None:
                med = np.nanmedian(norm[have]) if have.any() else np.nan
                usable[i, have & (np.abs(norm / med - 1) > m.disturbance_threshold)] = 2
            if m.disturbed is not None:
                usable[i, have & np.asarray(m.disturbed, dtype=np.bool_)] = 2
            kind[i], dim[i] = KIND_VECTOR, 3
            heading[i] = m.heading_only
            if m.heading_only:
                vertical = np.asarray(m.vertical, float)
        elif isinstance(m, QuaternionMeasurements):
            unit, _, have = _normalized(m.name, m.body_from_ref, n, 'quaternions')
            z[i, have] = unit[have]
            c = np.asarray(m.covariance, float)
            cov[i, :, :3, :3] = np.broadcast_to(c, (n, 3, 3))
            have &= np.all(np.isfinite(cov[i]), axis=(1, 2))
            usable[i, have] = 0
            kind[i], dim[i] = KIND_QUATERNION, 3
        elif isinstance(m, DihedralPairMeasurements):
            a = np.asarray(m.angles, float)
            if a.shape != (n, 2):
                msg = f'{m.name}: expected angles of shape ({n}, 2), found {a.shape}'
                raise ValueError(msg)
            have = np.all(np.isfinite(a), axis=1)
            z[i, have, :2] = a[have]
            ref[i] = _references(m.reference, n)
            cov[i, :, 0, 0] = cov[i, :, 1, 1] = m.sigma**2
            planes[i] = pair_planes(m.pair)
            usable[i, have] = 0
            kind[i], dim[i] = KIND_DIHEDRAL_PAIR, 2
        else:
            msg = f'expected Vector, Quaternion or DihedralPair measurements, found {type(m).__name__}'
            raise TypeError(msg)
    return PackedMeasurements(kind, z, ref, cov, planes, usable, heading, vertical, dim)


def model(packed: PackedMeasurements, s: int, k: int, q: NDArray[np.float64]):
    """(innovation (m,), H (m, 6), noise covariance (m, m)) of sensor ``s`` at epoch ``k``."""
    kd, m = int(packed.kind[s]), int(packed.dimension[s])
    z = packed.z[s, k]
    if kd == KIND_VECTOR:
        vert = packed.vertical if packed.heading_only[s] else None
        y, hm = vector_model(q, packed.reference[s, k], z[:3], vert)
    elif kd == KIND_QUATERNION:
        y, hm = quaternion_model(q, z)
    else:
        y, hm = dihedral_pair_model(q, packed.reference[s, k], packed.planes[s], z[:2])
    return y, hm, packed.covariance[s, k, :m, :m]


__all__ = [
    'KIND_DIHEDRAL_PAIR',
    'KIND_QUATERNION',
    'KIND_VECTOR',
    'DihedralPairMeasurements',
    'Measurement',
    'PackedMeasurements',
    'QuaternionMeasurements',
    'VectorMeasurements',
    'dihedral_pair_model',
    'model',
    'pack',
    'pair_planes',
    'quaternion_model',
    'rotation_matrix',
    'skew',
    'vector_model',
    'wrap_angle',
]
