"""The extrapolation shortcut of MARMOTTES §5, vectorized over blocks of epochs (geometric laws).

From the last solved epoch the attitude is extrapolated over a block of following epochs
with the last rotation vector, then every prediction is corrected at once by Gauss–Newton
steps on the three cone residuals (the small rotation δ in ``Q = exp(δ) Q_pred``; the
derivative of angle(Q u, a) is −(Q u ∧ a)·δ / sin angle). An epoch is accepted when its
residuals are within the thresholds, the correction is one Gauss–Newton can be trusted with, the sensors, re-measured at the corrected attitude, read their
values and are usable, the three constraints are well conditioned (near a bifurcation the
full scan finds the merging solutions and reports the ambiguity), and the refined series has no
jump from one epoch to the next (a jump means Gauss–Newton slid onto another branch). The
block stops at the first epoch that fails; that epoch goes to the
full family scan, as MARMOTTES's shortcut hands over to the full resolution.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.quaternions import (
    compose_xyzw,
    cross3,
    rotate_xyzw,
    rotvec_from_xyzw,
    xyzw_from_rotvec,
)

#: The largest correction of an extrapolated attitude Gauss–Newton is trusted with, rad.
MAX_CORRECTION = 0.3
#: A step between consecutive refined epochs larger than this many typical steps (and than
#: MIN_JUMP rad) is a jump to another branch.
JUMP_FACTOR = 20.0
MIN_JUMP = 2e-3
#: Epochs whose constraints are worse conditioned go to the full scan, which reports ambiguity.
MAX_CONDITION = 1e4


def refine_geometric(
    predicted_xyzw: NDArray[np.float64],
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    half_angles: NDArray[np.float64],
    *,
    tolerance: float = 1e-13,
    iterations: int = 5,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Gauss–Newton on three cone residuals at K epochs at once.

    Args:
        predicted_xyzw: Starting attitudes ``body_from_gcrf``, quaternions (K, 4), scalar last.
        targets_gcrf: Inertial targets, (K, 3, 3) (epoch, setpoint, xyz).
        axes_body: Cone axes, (K, 3, 3).
        half_angles: Half-angles, (K, 3).
        tolerance: Stop when every residual is below this, radians.
        iterations: At most this many Gauss–Newton steps.

    Returns:
        (corrected quaternions (K, 4), residuals (K, 3) rad, total correction angle (K,) rad,
        condition number of the constraints' Jacobian (K,)).
    """
    q = predicted_xyzw
    total = np.zeros((q.shape[0], 3))
    for _ in range(iterations + 1):
        seen = rotate_xyzw(q[:, None, :], targets_gcrf)  # all three targets at once, (K, 3, 3)
        rows, res = _rows_and_residuals(seen, axes_body, half_angles)
        if float(np.abs(res).max()) <= tolerance:
            break
        # J δ = −res with J's rows −(v ∧ a)/sin: Cramer's rule through cross products.
        delta = _solve3(-rows, -res)
        q = compose_xyzw(xyzw_from_rotvec(delta), q)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        total += delta
    # Conditioning of the three constraints: the rows are unit vectors, so |det| is 1 for three
    # orthogonal constraints and 0 at a bifurcation (two solutions merging, e.g. tangent cones),
    # where tiny residuals allow large attitude errors.
    det = np.abs(np.einsum('ki,ki->k', rows[:, 0], cross3(rows[:, 1], rows[:, 2])))
    with np.errstate(divide='ignore'):
        condition = 1.0 / det
    return q, res, np.linalg.norm(total, axis=1), condition


def _rows_and_residuals(
    seen: NDArray[np.float64], axes_body: NDArray[np.float64], half_angles: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    cross = cross3(seen, axes_body)
    sin = np.sqrt(np.einsum('kji,kji->kj', cross, cross))
    res = np.arctan2(sin, np.einsum('kji,kji->kj', seen, axes_body)) - half_angles
    return cross / np.maximum(sin, 1e-300)[..., None], res


def _solve3(m: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve m x = b for K 3×3 systems by Cramer's rule (0 where singular)."""
    c12 = cross3(m[:, 1], m[:, 2])
    c20 = cross3(m[:, 2], m[:, 0])
    c01 = cross3(m[:, 0], m[:, 1])
    det = np.einsum('ki,ki->k', m[:, 0], c12)
    with np.errstate(divide='ignore', invalid='ignore'):
        x = (b[:, 0, None] * c12 + b[:, 1, None] * c20 + b[:, 2, None] * c01) / det[:, None]
    return np.where(np.isfinite(x), x, 0.0)


def shortcut_block(
    start: Rotation,
    omega_body: NDArray[np.float64],
    t0_ns: int,
    t_ns: NDArray[np.int64],
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    half_angles: NDArray[np.float64],
    thresholds: NDArray[np.float64],
    accept: Callable[[NDArray[np.int64], Rotation], NDArray[np.bool_]],
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Extrapolate from (start, Ω) at ``t0_ns`` over the block, refine, and keep the good prefix.

    Returns:
        (number n of leading epochs accepted, their quaternions (n, 4), their residuals (n, 3)).
    """
    dt = (t_ns - t0_ns) * 1e-9
    start_q = np.broadcast_to(start.as_quat(), (dt.size, 4))
    predicted = compose_xyzw(xyzw_from_rotvec(-np.outer(dt, omega_body)), start_q)
    q, res, correction, condition = refine_geometric(
        predicted, targets_gcrf, axes_body, half_angles, tolerance=float(thresholds.min()) * 1e-3
    )
    good = (
        np.all(np.abs(res) <= thresholds[None, :], axis=1)
        & (correction < MAX_CORRECTION)
        & (condition < MAX_CONDITION)
    )
    # Branch check on the refined series itself: a jump to another solution branch shows as a
    # step between consecutive epochs far larger than the motion's own steps.
    chain = np.concatenate([start.as_quat()[None], q])
    conj = chain[:-1] * np.array([-1.0, -1.0, -1.0, 1.0])
    steps = np.linalg.norm(rotvec_from_xyzw(compose_xyzw(chain[1:], conj)), axis=1)
    typical = np.median(steps[good]) if good.any() else 0.0
    good &= steps <= max(JUMP_FACTOR * typical, MIN_JUMP)
    if good.any():
        rows = np.flatnonzero(good)
        ok = np.zeros_like(good)
        ok[rows] = accept(rows, Rotation.from_quat(q[rows]))
        good = ok
    bad = np.flatnonzero(~good)
    n = int(bad[0]) if bad.size else int(good.size)
    return n, q[:n], res[:n]


__all__ = [
    'JUMP_FACTOR',
    'MAX_CONDITION',
    'MAX_CORRECTION',
    'MIN_JUMP',
    'refine_geometric',
    'shortcut_block',
]
