"""The extrapolation shortcut of MARMOTTES §5, vectorized over blocks of epochs (geometric laws).

From the last solved epoch the attitude is extrapolated over a block of following epochs
with the last rotation vector, then every prediction is corrected at once by Gauss–Newton
steps on the three cone residuals (the small rotation δ in ``Q = exp(δ) Q_pred``; the
derivative of angle(Q u, a) is −(Q u ∧ a)·δ / sin angle). An epoch is accepted when its
residuals are within the thresholds, the correction is small (it stays on the branch the
extrapolation followed) and the sensors, re-measured at the corrected attitude, read their
values and are usable. The block stops at the first epoch that fails; that epoch goes to the
full family scan, as MARMOTTES's shortcut hands over to the full resolution.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

#: The largest correction an extrapolated attitude may take and still be "the same branch", rad.
MAX_CORRECTION = 0.02


def refine_geometric(
    predicted: Rotation,
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    half_angles: NDArray[np.float64],
    *,
    iterations: int = 4,
) -> tuple[Rotation, NDArray[np.float64], NDArray[np.float64]]:
    """Gauss–Newton on three cone residuals at K epochs at once.

    Args:
        predicted: Starting attitudes ``body_from_gcrf``, (K,).
        targets_gcrf: Inertial targets, (K, 3, 3) (epoch, setpoint, xyz).
        axes_body: Cone axes, (K, 3, 3).
        half_angles: Half-angles, (K, 3).
        iterations: Gauss–Newton steps.

    Returns:
        (corrected attitudes, residuals (K, 3) rad, total correction angle (K,) rad).
    """
    att = predicted
    total = np.zeros((len(predicted), 3))
    res = np.zeros((len(predicted), 3))
    for _ in range(iterations):
        seen = np.stack([att.apply(targets_gcrf[:, j]) for j in range(3)], axis=1)  # (K, 3, 3)
        cross = np.cross(seen, axes_body)
        sin = np.linalg.norm(cross, axis=-1)
        cos = np.einsum('kji,kji->kj', seen, axes_body)
        res = np.arctan2(sin, cos) - half_angles
        jac = -cross / np.maximum(sin, 1e-300)[..., None]  # (K, 3 residuals, 3 δ components)
        with np.errstate(all='ignore'):
            delta = -np.linalg.solve(jac, res[..., None])[..., 0]
        delta = np.where(np.isfinite(delta), delta, 0.0)
        att = Rotation.from_rotvec(delta) * att
        total += delta
    seen = np.stack([att.apply(targets_gcrf[:, j]) for j in range(3)], axis=1)
    cross = np.cross(seen, axes_body)
    res = np.arctan2(np.linalg.norm(cross, axis=-1), np.einsum('kji,kji->kj', seen, axes_body)) - half_angles
    return att, res, np.linalg.norm(total, axis=1)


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
) -> tuple[int, Rotation]:
    """Extrapolate from (start, Ω) at ``t0_ns`` over the block, refine, and keep the good prefix.

    Returns:
        (number of leading epochs accepted, their attitudes).
    """
    dt = (t_ns - t0_ns) * 1e-9
    predicted = Rotation.from_rotvec(-np.outer(dt, omega_body)) * start
    att, res, correction = refine_geometric(predicted, targets_gcrf, axes_body, half_angles)
    good = np.all(np.abs(res) <= thresholds[None, :], axis=1) & (correction < MAX_CORRECTION)
    if good.any():
        rows = np.flatnonzero(good)
        ok = np.zeros_like(good)
        ok[rows] = accept(rows, att[rows])
        good = ok
    bad = np.flatnonzero(~good)
    n = int(bad[0]) if bad.size else int(good.size)
    return n, att[:n]


__all__ = ['MAX_CORRECTION', 'refine_geometric', 'shortcut_block']
