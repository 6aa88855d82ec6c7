"""How well three setpoints fix the attitude at each epoch: the singular values of their rows.

At a solution Q, a small rotation δ (``Q ← exp(δ) Q``) changes the three residuals by
−J δ, the rows of J being those the shortcut's Gauss–Newton uses (``chain_kernel``): for a
cone (Q t ∧ a)/sin (unit), for a rate aᵀ J_l⁻¹(φ) with φ = log(Q Q_prevᵀ), its residual scaled to
an angle over the step. The singular values σ1 ≥ σ2 ≥ σ3 of J say how observable the attitude
is: σ3 (rad of residual per rad of attitude) goes to zero at a tangency of the cones or a
bifurcation, where two solutions merge and the setpoints no longer tell them apart; the
condition number σ1/σ3 is how much a residual at the threshold (or the sensors' noise) is
amplified into attitude error.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from reconstruct.chain_kernel import GEOMETRIC
from sensors.quaternions import compose_xyzw, rotate_xyzw, rotvec_from_xyzw

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def _cone_rows(q: NDArray, targets: NDArray, axes: NDArray) -> NDArray:
    v = rotate_xyzw(q, targets)
    c = np.cross(v, axes)
    n = np.linalg.norm(c, axis=1, keepdims=True)
    return c / np.where(n > 0, n, np.nan)


def _rate_rows(q: NDArray, q_prev: NDArray, axes: NDArray) -> NDArray:
    phi = rotvec_from_xyzw(compose_xyzw(q, q_prev * _CONJ))
    theta2 = np.einsum('ij,ij->i', phi, phi)
    theta = np.sqrt(theta2)
    with np.errstate(invalid='ignore', divide='ignore'):
        big = (1.0 - 0.5 * theta * np.sin(theta) / (1.0 - np.cos(theta))) / theta2
    c = np.where(theta < 1e-4, 1.0 / 12.0 + theta2 / 720.0, big)
    dot = np.einsum('ij,ij->i', axes, phi)
    return (
        axes
        + 0.5 * np.cross(phi, axes)
        + c[:, None] * (dot[:, None] * phi - theta2[:, None] * axes)
    )


def singular_values(
    kinds: NDArray[np.int64],
    targets: NDArray[np.float64],
    axes: NDArray[np.float64],
    q: NDArray[np.float64],
    q_prev: NDArray[np.float64],
) -> NDArray[np.float64]:
    """σ1 ≥ σ2 ≥ σ3 of the three rows at each epoch (N, 3); NaN where Q (or Q_prev) is unknown.

    Args:
        kinds: (3,) ``GEOMETRIC`` or ``KINEMATIC`` per setpoint.
        targets: (N, 3, 3) inertial targets (unused rows for rates).
        axes: (N, 3, 3) cone axes or gyro axes, satellite frame.
        q: (N, 4) solutions ``body_from_gcrf``, scalar last (NaN where none).
        q_prev: (N, 4) the attitude the step into each epoch starts from (rates only).
    """
    n = q.shape[0]
    rows = np.empty((n, 3, 3))
    for j, kind in enumerate(kinds):
        if kind == GEOMETRIC:
            rows[:, j] = _cone_rows(q, targets[:, j], axes[:, j])
        else:
            rows[:, j] = _rate_rows(q, q_prev, axes[:, j])
    good = np.all(np.isfinite(rows), axis=(1, 2))
    out = np.full((n, 3), np.nan)
    if good.any():
        out[good] = np.linalg.svd(rows[good], compute_uv=False)
    return out


__all__ = ['singular_values']
