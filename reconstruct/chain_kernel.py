"""The extrapolation shortcut for any law (geometric and kinematic setpoints), epoch after epoch.

A kinematic setpoint ties an epoch to the one before it (Ω · a = ω, Ω the mean rotation vector
over the step, MARMOTTES §5), so a block is solved as a chain: each epoch starts from its
predecessor carried on by the predecessor's rate, ``Q = exp(−Ω h) Q_prev``, and is corrected
by Gauss–Newton on its three residuals (the small rotation δ in ``Q ← exp(δ) Q``):

- geometric: angle(Q t, a) − μ (rad), row (Q t ∧ a)/sin, as ``refine_kernel``;
- kinematic: with φ = log(Q Q_prevᵀ) (so Ω = −φ/h), the residual scaled to an angle,
  (Ω · a − ω) h = −φ · a − ω h, and its row aᵀ J_l⁻¹(φ) (J_l the left Jacobian of SO(3):
  log(exp(δ) exp(φ)) ≈ φ + J_l⁻¹(φ) δ).

The chain stops at the first epoch whose residuals exceed their thresholds (a kinematic one
in rad/s), whose correction is too large for Gauss–Newton or whose constraints are
ill-conditioned: that epoch goes to the full scan. ``chain_loop`` is compiled (numba);
``chain_reference`` is the same arithmetic written plainly with numpy, for the tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

GEOMETRIC = 0
KINEMATIC = 1
#: A kinematic residual (an angle: the rate error times the step) is checked to no better than
#: this, rad: rounding in the step's rotation. Over a step of 1 ns (an initial attitude given
#: at the first epoch) the rate itself cannot be checked, only that the attitude did not turn.
ANGLE_FLOOR = 1e-12
#: A step shorter than this (s) gives no rate: the next step keeps the rate before it.
MIN_RATE_STEP_S = 1e-3


@njit(cache=True, inline='always')
def _qmul(ax, ay, az, aw, bx, by, bz, bw):
    return (
        aw * bx + bw * ax + (ay * bz - az * by),
        aw * by + bw * ay + (az * bx - ax * bz),
        aw * bz + bw * az + (ax * by - ay * bx),
        aw * bw - (ax * bx + ay * by + az * bz),
    )


@njit(cache=True, inline='always')
def _exp(d0, d1, d2):
    angle = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    f = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
    return d0 * f, d1 * f, d2 * f, np.cos(0.5 * angle)


@njit(cache=True, inline='always')
def _log(x, y, z, w):
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = np.sqrt(x * x + y * y + z * z)
    f = 2.0 / w * (1.0 - s * s / (3.0 * w * w)) if s < 1e-8 else 2.0 * np.arctan2(s, w) / s
    return x * f, y * f, z * f


@njit(cache=True)
def cone_residual(qx, qy, qz, qw, target, axis, half_angle, row):
    """angle(Q t, a) − μ of a cone at Q (scalar last); fills ``row`` with (Q t ∧ a)/sin."""
    tx, ty, tz = target[0], target[1], target[2]
    ax, ay, az = axis[0], axis[1], axis[2]
    ux = 2.0 * (qy * tz - qz * ty)
    uy = 2.0 * (qz * tx - qx * tz)
    uz = 2.0 * (qx * ty - qy * tx)
    vx = tx + qw * ux + (qy * uz - qz * uy)
    vy = ty + qw * uy + (qz * ux - qx * uz)
    vz = tz + qw * uz + (qx * uy - qy * ux)
    cx = vy * az - vz * ay
    cy = vz * ax - vx * az
    cz = vx * ay - vy * ax
    s = np.sqrt(cx * cx + cy * cy + cz * cz)
    inv = 1.0 / max(s, 1e-300)
    row[0], row[1], row[2] = cx * inv, cy * inv, cz * inv
    return np.arctan2(s, vx * ax + vy * ay + vz * az) - half_angle


@njit(cache=True)
def _row_residual(kind, q, p, target, axis, value, h, row):
    """Epoch residual of one setpoint at q (p: the previous attitude); fills ``row``."""
    qx, qy, qz, qw = q
    ax, ay, az = axis[0], axis[1], axis[2]
    if kind == GEOMETRIC:
        return cone_residual(qx, qy, qz, qw, target, axis, value, row)
    px, py, pz, pw = p
    d = _qmul(qx, qy, qz, qw, -px, -py, -pz, pw)
    f0, f1, f2 = _log(d[0], d[1], d[2], d[3])
    theta2 = f0 * f0 + f1 * f1 + f2 * f2
    theta = np.sqrt(theta2)
    if theta < 1e-4:
        c = 1.0 / 12.0 + theta2 / 720.0
    else:
        c = (1.0 - 0.5 * theta * np.sin(theta) / (1.0 - np.cos(theta))) / theta2
    # aᵀ J_l⁻¹(φ), J_l⁻¹ = I − ½ [φ]× + c [φ]×²; aᵀ[φ]× = (a ∧ φ)ᵀ, aᵀ[φ]×² = ((a·φ) φ − θ² a)ᵀ
    w0 = f1 * az - f2 * ay
    w1 = f2 * ax - f0 * az
    w2 = f0 * ay - f1 * ax
    dot = ax * f0 + ay * f1 + az * f2
    row[0] = ax + 0.5 * w0 + c * (dot * f0 - theta2 * ax)
    row[1] = ay + 0.5 * w1 + c * (dot * f1 - theta2 * ay)
    row[2] = az + 0.5 * w2 + c * (dot * f2 - theta2 * az)
    return -dot - value * h


@njit(cache=True)
def solve3(rows, res):
    """Solve rows · δ = res by Cramer's rule; returns (δ0, δ1, δ2, det)."""
    c00 = rows[1, 1] * rows[2, 2] - rows[1, 2] * rows[2, 1]
    c01 = rows[1, 2] * rows[2, 0] - rows[1, 0] * rows[2, 2]
    c02 = rows[1, 0] * rows[2, 1] - rows[1, 1] * rows[2, 0]
    det = rows[0, 0] * c00 + rows[0, 1] * c01 + rows[0, 2] * c02
    if det == 0.0:
        return 0.0, 0.0, 0.0, det
    c10 = rows[2, 1] * rows[0, 2] - rows[2, 2] * rows[0, 1]
    c11 = rows[2, 2] * rows[0, 0] - rows[2, 0] * rows[0, 2]
    c12 = rows[2, 0] * rows[0, 1] - rows[2, 1] * rows[0, 0]
    c20 = rows[0, 1] * rows[1, 2] - rows[0, 2] * rows[1, 1]
    c21 = rows[0, 2] * rows[1, 0] - rows[0, 0] * rows[1, 2]
    c22 = rows[0, 0] * rows[1, 1] - rows[0, 1] * rows[1, 0]
    inv = 1.0 / det
    return (
        (res[0] * c00 + res[1] * c10 + res[2] * c20) * inv,
        (res[0] * c01 + res[1] * c11 + res[2] * c21) * inv,
        (res[0] * c02 + res[1] * c12 + res[2] * c22) * inv,
        det,
    )


@njit(cache=True)
def chain_loop(
    q0, omega0, h, kinds, targets, axes, values, thresholds, iterations, max_correction,
    max_condition,
):  # fmt: skip
    """The chain (see the module); returns (n accepted, q, residuals, Ω, correction, condition).

    Residuals are rad for geometric setpoints, rad/s for kinematic ones, as ``thresholds``.
    """
    k_count = h.shape[0]
    q_out = np.full((k_count, 4), np.nan)
    res_out = np.full((k_count, 3), np.nan)
    w_out = np.full((k_count, 3), np.nan)
    corr = np.full(k_count, np.nan)
    cond = np.full(k_count, np.nan)
    rows = np.empty((3, 3))
    res = np.empty(3)
    tol = np.empty(3)
    bound = np.empty(3)
    p = (q0[0], q0[1], q0[2], q0[3])
    w = (omega0[0], omega0[1], omega0[2])
    for k in range(k_count):
        hk = h[k]
        if hk <= 0.0:
            return k, q_out, res_out, w_out, corr, cond
        e = _exp(-w[0] * hk, -w[1] * hk, -w[2] * hk)
        q = _qmul(e[0], e[1], e[2], e[3], p[0], p[1], p[2], p[3])
        for j in range(3):
            if kinds[j] == KINEMATIC:
                bound[j] = max(thresholds[j] * hk, ANGLE_FLOOR)
            else:
                bound[j] = thresholds[j]
            tol[j] = 1e-2 * bound[j]
        tot0 = tot1 = tot2 = 0.0
        det = 0.0
        for step in range(iterations + 1):
            done = True
            for j in range(3):
                res[j] = _row_residual(
                    kinds[j], q, p, targets[k, j], axes[k, j], values[k, j], hk, rows[j]
                )
                done = done and abs(res[j]) <= tol[j]
            d0, d1, d2, det = solve3(rows, res)
            if step == iterations or done or det == 0.0:
                break
            e = _exp(d0, d1, d2)
            n = _qmul(e[0], e[1], e[2], e[3], q[0], q[1], q[2], q[3])
            inv = 1.0 / np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3])
            q = (n[0] * inv, n[1] * inv, n[2] * inv, n[3] * inv)
            tot0 += d0
            tot1 += d1
            tot2 += d2
        if q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3] < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])
        ok = True
        for j in range(3):
            res_out[k, j] = res[j] / hk if kinds[j] == KINEMATIC else res[j]
            ok = ok and abs(res[j]) <= bound[j]
        corr[k] = np.sqrt(tot0 * tot0 + tot1 * tot1 + tot2 * tot2)
        cond[k] = 1.0 / abs(det) if det != 0.0 else np.inf
        q_out[k, 0], q_out[k, 1], q_out[k, 2], q_out[k, 3] = q
        if hk >= MIN_RATE_STEP_S:
            d = _qmul(q[0], q[1], q[2], q[3], -p[0], -p[1], -p[2], p[3])
            f = _log(d[0], d[1], d[2], d[3])
            w = (-f[0] / hk, -f[1] / hk, -f[2] / hk)
            w_out[k, 0], w_out[k, 1], w_out[k, 2] = w
        if not (ok and corr[k] < max_correction and cond[k] < max_condition):
            return k, q_out, res_out, w_out, corr, cond
        p = q
    return k_count, q_out, res_out, w_out, corr, cond


def chain_reference(
    q0: NDArray, omega0: NDArray, h: NDArray, kinds: NDArray, targets: NDArray, axes: NDArray,
    values: NDArray, thresholds: NDArray, iterations: int, max_correction: float,
    max_condition: float,
) -> tuple[int, NDArray, NDArray, NDArray, NDArray, NDArray]:  # fmt: skip
    """``chain_loop`` in plain numpy with scipy's rotations (the tests' reference)."""
    from scipy.spatial.transform import Rotation

    k_count = h.size
    q_out, res_out, w_out = (np.full((k_count, m), np.nan) for m in (4, 3, 3))
    corr, cond = np.full(k_count, np.nan), np.full(k_count, np.nan)
    p, w = Rotation.from_quat(q0), np.asarray(omega0, float)
    for k in range(k_count):
        hk = float(h[k])
        if hk <= 0:
            return k, q_out, res_out, w_out, corr, cond
        q = Rotation.from_rotvec(-w * hk) * p
        scale = np.where(kinds == KINEMATIC, hk, 1.0)
        bound = np.where(kinds == KINEMATIC, np.maximum(thresholds * hk, ANGLE_FLOOR), thresholds)
        total = np.zeros(3)
        for step in range(iterations + 1):
            rows, res = np.empty((3, 3)), np.empty(3)
            phi = (q * p.inv()).as_rotvec()
            for j in range(3):
                a = axes[k, j]
                if kinds[j] == GEOMETRIC:
                    v = q.apply(targets[k, j])
                    c = np.cross(v, a)
                    rows[j] = c / max(np.linalg.norm(c), 1e-300)
                    res[j] = np.arctan2(np.linalg.norm(c), v @ a) - values[k, j]
                else:
                    rows[j] = a @ _left_jacobian_inverse(phi)
                    res[j] = -phi @ a - values[k, j] * hk
            det = float(np.linalg.det(rows))
            done = bool(np.all(np.abs(res) <= 1e-2 * bound))
            if step == iterations or done or det == 0.0:
                break
            delta = np.linalg.solve(rows, res)
            q = Rotation.from_rotvec(delta) * q
            total += delta
        qq = q.as_quat()
        if qq @ p.as_quat() < 0:
            qq = -qq
        res_out[k] = res / scale
        corr[k], cond[k] = np.linalg.norm(total), 1.0 / abs(det) if det else np.inf
        q_out[k] = qq
        if hk >= MIN_RATE_STEP_S:
            w = -(q * p.inv()).as_rotvec() / hk
            w_out[k] = w
        ok = np.all(np.abs(res) <= bound)
        if not (ok and corr[k] < max_correction and cond[k] < max_condition):
            return k, q_out, res_out, w_out, corr, cond
        p = q
    return k_count, q_out, res_out, w_out, corr, cond


def _left_jacobian_inverse(phi: NDArray) -> NDArray:
    """J_l⁻¹(φ) of SO(3) (Barfoot, eq. 7.80), a 3×3 matrix."""
    theta = float(np.linalg.norm(phi))
    hat = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if theta < 1e-4:
        c = 1 / 12 + theta**2 / 720
    else:
        c = (1 - 0.5 * theta * np.sin(theta) / (1 - np.cos(theta))) / theta**2
    return np.eye(3) - 0.5 * hat + c * hat @ hat


__all__ = [
    'ANGLE_FLOOR',
    'GEOMETRIC',
    'KINEMATIC',
    'MIN_RATE_STEP_S',
    'chain_loop',
    'chain_reference',
]
