"""Attitude from one epoch's readings alone, for the filter's start and its recoveries.

``deterministic_attitude``: the most precise measured quaternion at the epoch, or the SVD
solution of Wahba's problem for its usable directions with Shuster's covariance;
``recovery_variance``: how much attitude noise makes a jump to such a solution a typical
error (``attitude_filter``'s re-initialization and lock-out recovery).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from reconstruct.filter_measurements import (
    KIND_DIHEDRAL_PAIR,
    KIND_QUATERNION,
    KIND_VECTOR,
    Measurement,
    PackedMeasurements,
    pack,
)

#: Directions closer than this sine to parallel do not make a deterministic attitude.
MIN_DIRECTION_SINE = 0.05


def directions_at(measurements: list[Measurement], packed: PackedMeasurements, k: int):
    """The usable directions at epoch k: (body (M, 3), reference (M, 3), σ (M,), sensors)."""
    body, ref, sig, used = [], [], [], []
    for i, m in enumerate(measurements):
        if packed.usable[i, k] != 0:
            continue
        if packed.kind[i] == KIND_VECTOR:
            body.append(packed.z[i, k, :3])
            sig.append(float(np.sqrt(packed.covariance[i, k, 0, 0])))
        elif packed.kind[i] == KIND_DIHEDRAL_PAIR:
            angles = packed.z[i, k, :2][None]
            d = m.pair.direction_body(angles)[0]
            if not np.all(np.isfinite(d)):
                continue
            body.append(d)
            # the angles' σ times the direction's largest sensitivity there (conservative)
            sig.append(m.sigma * max(1.0, float(m.pair.sensitivity(angles)[0])))
        else:
            continue
        ref.append(packed.reference[i, k])
        used.append(i)
    return np.array(body), np.array(ref), np.array(sig), used


def deterministic_attitude(
    measurements: list[Measurement], packed: PackedMeasurements, k: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[int]] | None:
    """A deterministic ``body_from_ref`` at epoch k with its error covariance, and the sensors used.

    The most precise measured quaternion if there is one, otherwise the SVD solution of Wahba's
    problem for the usable directions (two or more, not all parallel), weighted by 1/σ², with
    Shuster's covariance. None when the epoch has neither.
    """
    from reconstruct.wahba import shuster_covariance, svd_wahba

    quats = [
        i for i in range(len(measurements))
        if packed.kind[i] == KIND_QUATERNION and packed.usable[i, k] == 0
    ]  # fmt: skip
    if quats:
        i = min(quats, key=lambda j: float(np.trace(packed.covariance[j, k])))
        return packed.z[i, k].copy(), packed.covariance[i, k].copy(), [i]
    body, ref, sig, used = directions_at(measurements, packed, k)
    if len(used) < 2:
        return None
    sines = np.linalg.norm(np.cross(body[:, None], body[None, :]), axis=2)
    if sines.max() < MIN_DIRECTION_SINE:
        return None
    q = np.asarray(svd_wahba(body, ref, sig**-2).as_quat()).reshape(4)
    return q, shuster_covariance(body[None], sig[None])[0], used


def solvable_epochs(packed: PackedMeasurements) -> NDArray[np.bool_]:
    """Epochs that may have a deterministic attitude: a quaternion, or two or more directions."""
    ok = packed.usable == 0
    quat = (ok & (packed.kind == KIND_QUATERNION)[:, None]).any(axis=0)
    directions = (ok & (packed.kind != KIND_QUATERNION)[:, None]).sum(axis=0)
    return quat | (directions >= 2)


def recovery_variance(jump: NDArray[np.float64], covariance: NDArray[np.float64]) -> float:
    """The isotropic variance V (rad²) that makes ``jump`` a typical 3-D error.

    The smallest V ≥ 0 with jumpᵀ (covariance + V I)⁻¹ jump ≤ 3, the mean of a χ² with 3
    degrees of freedom (bisection; 0 when the covariance already covers the jump).
    """

    def nis(v: float) -> float:
        return float(jump @ np.linalg.solve(covariance + np.eye(3) * v, jump))

    if nis(0.0) <= 3.0:
        return 0.0
    lo, hi = 0.0, float(jump @ jump)  # nis(|jump|²) < 1
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if nis(mid) > 3.0 else (lo, mid)
    return hi


def first_deterministic_attitude(
    measurements: list[Measurement], n: int
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]] | None:
    """The first of ``n`` epochs with a deterministic attitude (``deterministic_attitude``).

    Returns (epoch, ``body_from_ref``, covariance), or None.
    """
    packed = pack(measurements, n)
    for k in np.flatnonzero(solvable_epochs(packed)):
        solution = deterministic_attitude(measurements, packed, int(k))
        if solution is not None:
            return int(k), solution[0], solution[1]
    return None


__all__ = [
    'MIN_DIRECTION_SINE',
    'deterministic_attitude',
    'directions_at',
    'first_deterministic_attitude',
    'recovery_variance',
    'solvable_epochs',
]
