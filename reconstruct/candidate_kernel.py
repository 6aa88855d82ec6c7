"""The candidates of one epoch's full scan, compiled: residuals, polish, merge, choice.

A setpoint is one row (``THIRD_ROW`` numbers): [kind (``CONE`` or ``RATE_SETPOINT``), target
or rate axis (3), satellite axis (3), half-angle or rate, step h, previous attitude (9)]. Its
residual at an attitude is ``resolver.residuals``'s: the angle from the cone (rad), or the
step's mean rotation vector on the rate axis less the rate (rad/s). The candidates the scan
found (``scan_kernel``) are refined by Newton steps on all three residuals (``polish``'s
arithmetic), merged where closer than a tolerance and ordered by their distance to the
extrapolated attitude. 3×3 products are loops: numba's np.dot, np.linalg, np.sort and
slice assignment cost seconds of compilation each, more than this whole module's arithmetic.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.kernel_copies import put1, put2

#: a setpoint row's kinds and length (see the module)
CONE, RATE_SETPOINT = 0, 1
THIRD_ROW = 18

_OPTS = {'cache': True, 'error_model': 'numpy'}


@njit(**_OPTS)
def _finite(v):
    ok = True  # (numba compiles no generator inside all())
    for x in v:
        ok = ok and np.isfinite(x)
    return ok


@njit(**_OPTS)
def _maxabs(v):
    top = 0.0
    for x in v:
        top = max(top, abs(x))
    return top


@njit(**_OPTS)
def mm(a, b):
    """The product of two 3×3 matrices, a · b."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(**_OPTS)
def mmt(a, b):
    """The product of a 3×3 matrix and another's transpose, a · bᵀ."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[j, 0] + a[i, 1] * b[j, 1] + a[i, 2] * b[j, 2]
    return out


@njit(**_OPTS)
def mat(v, start):
    """The 3×3 matrix stored row-major in v[start:start + 9]."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = v[start + 3 * i + j]
    return out


# --- the candidates polished on all three residuals ----------------------------------------
@njit(**_OPTS)
def _quaternion(m):
    """Unit quaternion (x, y, z, w) of a rotation matrix, w ≥ 0 (scipy's ``from_matrix``)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    q = np.empty(4)
    big = 3
    best = tr
    for i in range(3):
        if m[i, i] > best:
            best, big = m[i, i], i
    if big == 3:
        q[0], q[1], q[2] = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]
        q[3] = 1.0 + tr
    else:
        i = big
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1.0 - tr + 2.0 * m[i, i]
        q[j] = m[j, i] + m[i, j]
        q[k] = m[k, i] + m[i, k]
        q[3] = m[k, j] - m[j, k]
    norm = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    if q[3] < 0:
        norm = -norm
    for i in range(4):
        q[i] = q[i] / norm
    return q


@njit(**_OPTS)
def _rotvec(m):
    """Rotation vector (rad) of a rotation matrix (scipy's ``as_rotvec``)."""
    q = _quaternion(m)
    s = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2)
    angle = 2.0 * np.arctan2(s, q[3])
    if angle <= 1e-3:
        scale = 2.0 + angle**2 / 12.0 + 7.0 * angle**4 / 2880.0
    else:
        scale = angle / np.sin(angle / 2.0)
    out = np.empty(3)
    for i in range(3):
        out[i] = q[i] * scale
    return out


@njit(**_OPTS)
def _exp_matrix(r):
    """The rotation matrix of a rotation vector r (rad), Rodrigues."""
    angle = np.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
    if angle < 1e-6:
        a, b = 1.0 - angle**2 / 6.0, 0.5 - angle**2 / 24.0
    else:
        a, b = np.sin(angle) / angle, (1.0 - np.cos(angle)) / angle**2
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            # I + a [r]× + b [r]×², with [r]×² = r rᵀ − |r|² I
            eye = 1.0 if i == j else 0.0
            skew = 0.0
            if i != j:
                skew = (1.0 if (j - i) % 3 == 2 else -1.0) * r[3 - i - j]
            out[i, j] = eye + a * skew + b * (r[i] * r[j] - angle**2 * eye)
    return out


@njit(**_OPTS)
def setpoint_residuals(rows, q, has_prev):
    """Residual of each setpoint row at attitude q (``resolver.residuals``): rad, or rad/s."""
    out = np.empty(rows.shape[0])
    for r in range(rows.shape[0]):
        g = rows[r]
        if int(g[0]) == CONE:
            c = 0.0
            for i in range(3):
                seen = q[i, 0] * g[1] + q[i, 1] * g[2] + q[i, 2] * g[3]
                c += seen * g[4 + i]
            out[r] = np.arccos(min(max(c, -1.0), 1.0)) - g[7]
        elif not has_prev:
            out[r] = np.nan
        else:
            omega = _rotvec(mmt(mat(g, 9), q)) / g[8]
            out[r] = omega[0] * g[1] + omega[1] * g[2] + omega[2] * g[3] - g[7]
    return out


@njit(**_OPTS)
def _pseudo_solve(a, r, rcond):
    """The least-squares x = A⁺ r of a 3×3 A, singular values under rcond × the largest dropped.

    One-sided Jacobi (Hestenes): plane rotations V on the right orthogonalize A's columns,
    A V = U Σ; then A⁺ r = Σ_i v_i (u_i · r) / σ_i. Accurate for small singular values, which
    the normal equations would square.
    """
    u = a.copy()
    v = np.zeros((3, 3))
    for i in range(3):
        v[i, i] = 1.0
    for _ in range(30):
        rotated = False
        for p in range(2):
            for q in range(p + 1, 3):
                alpha = u[0, p] ** 2 + u[1, p] ** 2 + u[2, p] ** 2
                beta = u[0, q] ** 2 + u[1, q] ** 2 + u[2, q] ** 2
                gamma = u[0, p] * u[0, q] + u[1, p] * u[1, q] + u[2, p] * u[2, q]
                if abs(gamma) <= 1e-300 or abs(gamma) <= 1e-17 * np.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = np.sign(zeta) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta)) if zeta != 0 else 1.0
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for m in range(3):
                    up, uq = u[m, p], u[m, q]
                    u[m, p], u[m, q] = c * up - s * uq, s * up + c * uq
                    vp, vq = v[m, p], v[m, q]
                    v[m, p], v[m, q] = c * vp - s * vq, s * vp + c * vq
        if not rotated:
            break
    sigma = np.empty(3)
    for j in range(3):
        sigma[j] = np.sqrt(u[0, j] ** 2 + u[1, j] ** 2 + u[2, j] ** 2)
    top = max(sigma[0], sigma[1], sigma[2])
    x = np.zeros(3)
    for j in range(3):
        if sigma[j] > rcond * top and sigma[j] > 0.0:
            coef = (u[0, j] * r[0] + u[1, j] * r[1] + u[2, j] * r[2]) / sigma[j] ** 2
            for m in range(3):
                x[m] += v[m, j] * coef
    return x


@njit(**_OPTS)
def _newton_step(rows, q, res, has_prev, step):
    """δ = −J⁺ r, J by central differences of the residuals in exp(δ) q (rcond 1e-8)."""
    jac = np.empty((rows.shape[0], 3))
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = step
        plus = setpoint_residuals(rows, mm(_exp_matrix(e), q), has_prev)
        e[axis] = -step
        minus = setpoint_residuals(rows, mm(_exp_matrix(e), q), has_prev)
        for r in range(rows.shape[0]):
            jac[r, axis] = (plus[r] - minus[r]) / (2 * step)
    x = _pseudo_solve(jac, res, 1e-8)
    for i in range(3):
        x[i] = -x[i]
    return x


@njit(**_OPTS)
def polish_candidates(rows, att, has_prev, iterations, step, max_move):
    """Candidates refined by Newton steps on all three residuals (``resolver.polish``).

    A step is kept only where it lowers the largest residual and keeps the candidate within
    ``max_move`` rad of where the scan put it.

    Returns:
        The polished attitudes (K, 3, 3) and their residuals (K, 3).
    """
    k = att.shape[0]
    out = att.copy()
    res = np.empty((k, rows.shape[0]))
    for i in range(k):
        put1(res[i], setpoint_residuals(rows, att[i], has_prev))
    if not _finite(res.ravel()):
        return out, res
    for i in range(k):
        q = att[i].copy()
        r = res[i].copy()
        for _ in range(iterations):
            trial = mm(_exp_matrix(_newton_step(rows, q, r, has_prev, step)), q)
            tr = setpoint_residuals(rows, trial, has_prev)
            if not _finite(tr) or _maxabs(tr) >= _maxabs(r):
                break
            d = _quaternion(mmt(trial, att[i]))
            moved = 2.0 * np.arctan2(np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2), d[3])
            if moved > max_move:
                break
            q, r = trial, tr
        put2(out[i], q)
        put1(res[i], r)
    return out, res


@njit(**_OPTS)
def quaternions(att):
    """Scalar-last unit quaternions (K, 4) of rotation matrices (K, 3, 3)."""
    out = np.empty((att.shape[0], 4))
    for i in range(att.shape[0]):
        put1(out[i], _quaternion(att[i]))
    return out


@njit(**_OPTS)
def angle_between(a, b):
    """The angle (rad) of the rotation a · bᵀ between two attitudes (3×3 each)."""
    d = _quaternion(mmt(a, b))
    return 2.0 * np.arctan2(np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2), d[3])


@njit(**_OPTS)
def distinct(att, tol):
    """Indices of the attitudes (K, 3, 3) kept when those within ``tol`` rad of a kept one merge."""
    keep = np.empty(att.shape[0], dtype=np.int64)
    n = 0
    for i in range(att.shape[0]):
        new = True
        for j in range(n):
            if angle_between(att[i], att[keep[j]]) <= tol:
                new = False
                break
        if new:
            keep[n] = i
            n += 1
    return keep[:n]


@njit(**_OPTS)
def angles_to(att, ref):
    """The angle (rad) from each attitude (K, 3, 3) to ``ref`` (3×3)."""
    out = np.empty(att.shape[0])
    for i in range(att.shape[0]):
        out[i] = angle_between(att[i], ref)
    return out


@njit(**_OPTS)
def step_rate(prev, q, h):
    """The mean rotation vector (rad/s) over a step from ``prev`` to ``q``: log(prev qᵀ)/h."""
    return _rotvec(mmt(prev, q)) / h


@njit(**_OPTS)
def extrapolate(prev, omega, h):
    """exp(−Ω h) · prev: the previous attitude carried on by its rotation (3×3)."""
    step = np.empty(3)
    for i in range(3):
        step[i] = -omega[i] * h
    return mm(_exp_matrix(step), prev)


__all__ = [
    'CONE', 'RATE_SETPOINT', 'THIRD_ROW', 'angle_between', 'angles_to', 'distinct', 'extrapolate',
    'mat', 'mm', 'mmt', 'polish_candidates', 'quaternions', 'setpoint_residuals', 'step_rate',
]  # fmt: skip
