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
from numba import njit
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
    return _singular_values_3x3(rows)


@njit(cache=True)
def _singular_values_3x3(rows):
    """σ1 ≥ σ2 ≥ σ3 of each 3×3 matrix (NaN where a row is unknown), compiled.

    σ1, σ2: √ of the eigenvalues of JᵀJ in closed form (Smith's trigonometric solution); σ3:
    |det J| / (σ1 σ2), accurate where the rows are nearly dependent.
    """
    n = rows.shape[0]
    out = np.full((n, 3), np.nan)
    for k in range(n):
        j = rows[k]
        if not np.all(np.isfinite(j)):
            continue
        a = j.T @ j
        p1 = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        q = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
        p2 = (a[0, 0] - q) ** 2 + (a[1, 1] - q) ** 2 + (a[2, 2] - q) ** 2 + 2.0 * p1
        if p2 <= 0.0:
            e1 = e2 = e3 = q
        else:
            pp = np.sqrt(p2 / 6.0)
            b = (a - q * np.eye(3)) / pp
            det = (
                b[0, 0] * (b[1, 1] * b[2, 2] - b[1, 2] * b[2, 1])
                - b[0, 1] * (b[1, 0] * b[2, 2] - b[1, 2] * b[2, 0])
                + b[0, 2] * (b[1, 0] * b[2, 1] - b[1, 1] * b[2, 0])
            )
            r = min(max(det / 2.0, -1.0), 1.0)
            phi = np.arccos(r) / 3.0
            e1 = q + 2.0 * pp * np.cos(phi)
            e3 = q + 2.0 * pp * np.cos(phi + 2.0 * np.pi / 3.0)
            e2 = 3.0 * q - e1 - e3
        s1, s2 = np.sqrt(max(e1, 0.0)), np.sqrt(max(e2, 0.0))
        out[k, 0], out[k, 1] = s1, s2
        # σ3 from |det J| = σ1 σ2 σ3: a determinant keeps its relative accuracy near a
        # bifurcation, where √λ3 would keep only √(rounding of λ1)
        det_j = (
            j[0, 0] * (j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1])
            - j[0, 1] * (j[1, 0] * j[2, 2] - j[1, 2] * j[2, 0])
            + j[0, 2] * (j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0])
        )
        out[k, 2] = abs(det_j) / (s1 * s2) if s1 * s2 > 0.0 else np.sqrt(max(e3, 0.0))
    return out


__all__ = ['singular_values']
