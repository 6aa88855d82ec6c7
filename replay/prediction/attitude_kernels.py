"""Compiled loops for predicted attitude at a million epochs (numba, cached).

The same arithmetic as the numpy code they replace in ``predicted_attitude`` and
``attitude_laws`` (which ``tests/`` checks them against), one pass per epoch instead of one
numpy temporary per operation. Quaternions are scalar last, ``body_from_gcrf``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def continuous_nan(q):
    """Copy of q (N, 4) with consecutive finite rows in one hemisphere (NaN rows kept)."""
    out = q.copy()
    prev = -1
    for i in range(out.shape[0]):
        if not np.isfinite(out[i, 0]):
            continue
        if prev >= 0:
            d = out[i, 0] * out[prev, 0] + out[i, 1] * out[prev, 1]
            d += out[i, 2] * out[prev, 2] + out[i, 3] * out[prev, 3]
            if d < 0.0:
                for j in range(4):
                    out[i, j] = -out[i, j]
        prev = i
    return out


@njit(cache=True)
def _normalize_into(i, x, y, z, w, dx, dy, dz, dw, q_out, w_out):
    """Unit quaternion and body rate of an unnormalized interpolant (see ``_normalized_with_rate``)."""
    inv = 1.0 / np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x * inv, y * inv, z * inv, w * inv
    dot = x * dx + y * dy + z * dz + w * dw
    dx, dy, dz, dw = (
        (dx - x * dot) * inv,
        (dy - y * dot) * inv,
        (dz - z * dot) * inv,
        (dw - w * dot) * inv,
    )
    q_out[i, 0], q_out[i, 1], q_out[i, 2], q_out[i, 3] = x, y, z, w
    w_out[i, 0] = 2.0 * (-w * dx + dw * x - y * dz + z * dy)
    w_out[i, 1] = 2.0 * (-w * dy + dw * y - z * dx + x * dz)
    w_out[i, 2] = 2.0 * (-w * dz + dw * z - x * dy + y * dx)


@njit(cache=True)
def lagrange_eval(coeff, centre, scale, which, xi):
    """Window polynomials at epochs: coefficients (W, deg + 1, 4) ascending in u = (x − c)/s.

    Returns the unit quaternions (N, 4) and body rates (N, 3).
    """
    n = xi.size
    deg = coeff.shape[1] - 1
    q_out = np.empty((n, 4))
    w_out = np.empty((n, 3))
    val = np.empty(4)
    der = np.empty(4)
    for i in range(n):
        k = which[i]
        u = (xi[i] - centre[k]) / scale[k]
        for j in range(4):
            val[j] = coeff[k, deg, j]
            der[j] = 0.0
        for p in range(deg - 1, -1, -1):
            for j in range(4):
                der[j] = der[j] * u + val[j]
                val[j] = val[j] * u + coeff[k, p, j]
        s = 1.0 / scale[k]
        _normalize_into(
            i, val[0], val[1], val[2], val[3], der[0] * s, der[1] * s, der[2] * s, der[3] * s,
            q_out, w_out,
        )  # fmt: skip
    return q_out, w_out


@njit(cache=True)
def slerp_eval(x, q_nodes, rel, seg, xi):
    """Constant-rate interpolation: q = exp(a · rel_k) ⊗ q_k, ω = −rel_k / h_k.

    ``rel`` (K − 1, 3): the rotation vector of ``q_{k+1} ⊗ q_k*`` per segment.
    """
    n = xi.size
    q_out = np.empty((n, 4))
    w_out = np.empty((n, 3))
    for i in range(n):
        k = seg[i]
        h = x[k + 1] - x[k]
        a = (xi[i] - x[k]) / h
        ex, ey, ez = a * rel[k, 0], a * rel[k, 1], a * rel[k, 2]
        angle = np.sqrt(ex * ex + ey * ey + ez * ez)
        f = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
        ex, ey, ez, ew = ex * f, ey * f, ez * f, np.cos(0.5 * angle)
        bx, by, bz, bw = q_nodes[k, 0], q_nodes[k, 1], q_nodes[k, 2], q_nodes[k, 3]
        q_out[i, 0] = ew * bx + bw * ex + ey * bz - ez * by
        q_out[i, 1] = ew * by + bw * ey + ez * bx - ex * bz
        q_out[i, 2] = ew * bz + bw * ez + ex * by - ey * bx
        q_out[i, 3] = ew * bw - ex * bx - ey * by - ez * bz
        for j in range(3):
            w_out[i, j] = -rel[k, j] / h
    return q_out, w_out


@njit(cache=True)
def hermite_eval(x, q_nodes, qd_nodes, seg, xi):
    """Cubic Hermite interpolation of quaternions with their derivatives at the nodes."""
    n = xi.size
    q_out = np.empty((n, 4))
    w_out = np.empty((n, 3))
    val = np.empty(4)
    der = np.empty(4)
    for i in range(n):
        k = seg[i]
        h = x[k + 1] - x[k]
        s = (xi[i] - x[k]) / h
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        for j in range(4):
            ql, qr, dl, dr = q_nodes[k, j], q_nodes[k + 1, j], qd_nodes[k, j], qd_nodes[k + 1, j]
            val[j] = h00 * ql + h10 * h * dl + h01 * qr + h11 * h * dr
            der[j] = (d00 * ql + d01 * qr) / h + d10 * dl + d11 * dr
        _normalize_into(
            i, val[0], val[1], val[2], val[3], der[0], der[1], der[2], der[3], q_out, w_out
        )
    return q_out, w_out


@njit(cache=True)
def spin_about_z(axis_from_gcrf, w_axis, angle, spin_rate):
    """``body_from_gcrf = Rz(angle)ᵀ · axis_from_gcrf`` and ω_body = Rz(angle)ᵀ ω_axis + Ω̇ ẑ."""
    n = angle.size
    q = np.empty((n, 4))
    w = np.empty((n, 3))
    for i in range(n):
        c, s = np.cos(0.5 * angle[i]), np.sin(0.5 * angle[i])
        # (0, 0, −s, c) ⊗ b
        bx, by, bz, bw = (
            axis_from_gcrf[i, 0],
            axis_from_gcrf[i, 1],
            axis_from_gcrf[i, 2],
            axis_from_gcrf[i, 3],
        )
        q[i, 0] = c * bx + s * by
        q[i, 1] = c * by - s * bx
        q[i, 2] = c * bz - s * bw
        q[i, 3] = c * bw + s * bz
        ca, sa = np.cos(angle[i]), np.sin(angle[i])
        w[i, 0] = ca * w_axis[i, 0] + sa * w_axis[i, 1]
        w[i, 1] = -sa * w_axis[i, 0] + ca * w_axis[i, 1]
        w[i, 2] = w_axis[i, 2] + spin_rate
    return q, w


@njit(cache=True)
def harmonic_tables(angle, kmax):
    """Sin kθ and cos kθ for k = 1 … kmax, (kmax, N) each, by the angle-addition recurrence.

    The recurrence's rounding grows like k·ε (1e-14 at k = 25), far below the theory's terms.
    """
    n = angle.size
    sin = np.empty((kmax, n))
    cos = np.empty((kmax, n))
    for i in range(n):  # row-major passes: every row is written contiguously
        sin[0, i], cos[0, i] = np.sin(angle[i]), np.cos(angle[i])
    for k in range(1, kmax):
        for i in range(n):
            s1, c1 = sin[0, i], cos[0, i]
            sin[k, i] = sin[k - 1, i] * c1 + cos[k - 1, i] * s1
            cos[k, i] = cos[k - 1, i] * c1 - sin[k - 1, i] * s1
    return sin, cos


@njit(cache=True)
def euler_123_attitude(angles, rates):
    """``body_from_oxyz`` (N, 4) and body rates (N, 3) of Bois's 1-2-3 angles (α, β, γ).

    ``oxyz_from_body = Rx(α) Ry(β) Rz(γ)`` (intrinsic, active); the rate is Bois's eq. (1):
    p = α̇ cos β cos γ + β̇ sin γ, q = −α̇ cos β sin γ + β̇ cos γ, r = α̇ sin β + γ̇.
    """
    n = angles.shape[0]
    q = np.empty((n, 4))
    w = np.empty((n, 3))
    for i in range(n):
        a, b, g = angles[i, 0], angles[i, 1], angles[i, 2]
        c1, c2, c3 = np.cos(0.5 * a), np.cos(0.5 * b), np.cos(0.5 * g)
        s1, s2, s3 = np.sin(0.5 * a), np.sin(0.5 * b), np.sin(0.5 * g)
        ax, ay, az, aw = s1 * c2, c1 * s2, s1 * s2, c1 * c2  # qx(α) ⊗ qy(β)
        # conj(qx ⊗ qy ⊗ qz(γ))
        q[i, 0] = -(c3 * ax + s3 * ay)
        q[i, 1] = -(c3 * ay - s3 * ax)
        q[i, 2] = -(c3 * az + s3 * aw)
        q[i, 3] = c3 * aw - s3 * az
        cb, sb, cg, sg = np.cos(b), np.sin(b), np.cos(g), np.sin(g)
        ad, bd, gd = rates[i, 0], rates[i, 1], rates[i, 2]
        w[i, 0] = ad * cb * cg + bd * sg
        w[i, 1] = -ad * cb * sg + bd * cg
        w[i, 2] = ad * sb + gd
    return q, w


@njit(cache=True)
def quaternion_from_rows(m, i, q):
    """Row i of q: the quaternion of the rotation matrix m (3, 3), Shepperd's method."""
    m00, m11, m22 = m[0, 0], m[1, 1], m[2, 2]
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        big = 2.0 * np.sqrt(max(1.0 + tr, 0.0))
        x, y, z, w = (
            (m[2, 1] - m[1, 2]) / big,
            (m[0, 2] - m[2, 0]) / big,
            (m[1, 0] - m[0, 1]) / big,
            0.25 * big,
        )
    elif m00 >= m11 and m00 >= m22:
        big = 2.0 * np.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        x, y, z, w = (
            0.25 * big,
            (m[0, 1] + m[1, 0]) / big,
            (m[0, 2] + m[2, 0]) / big,
            (m[2, 1] - m[1, 2]) / big,
        )
    elif m11 >= m22:
        big = 2.0 * np.sqrt(max(1.0 + m11 - m00 - m22, 0.0))
        x, y, z, w = (
            (m[0, 1] + m[1, 0]) / big,
            0.25 * big,
            (m[1, 2] + m[2, 1]) / big,
            (m[0, 2] - m[2, 0]) / big,
        )
    else:
        big = 2.0 * np.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        x, y, z, w = (
            (m[0, 2] + m[2, 0]) / big,
            (m[1, 2] + m[2, 1]) / big,
            0.25 * big,
            (m[1, 0] - m[0, 1]) / big,
        )
    inv = 1.0 / np.sqrt(x * x + y * y + z * z + w * w)
    q[i, 0], q[i, 1], q[i, 2], q[i, 3] = x * inv, y * inv, z * inv, w * inv


@njit(cache=True)
def local_orbital(r, v, acc, frame, offset):
    """``body_from_gcrf`` (N, 4) and ω_body (N, 3) of a local orbital frame with an offset.

    ``frame``: 0 lvlh (x = ŝ, y = −ŵ, z = −q̂), 1 qsw. ``offset``: ``body_from_local`` (3, 3).
    The frame turns at |h|/r² about the orbit normal and at r (a·ŵ)/|h| about the radius.
    """
    n = r.shape[0]
    q = np.empty((n, 4))
    w = np.empty((n, 3))
    rows = np.empty((3, 3))
    m = np.empty((3, 3))
    wl = np.empty(3)
    for i in range(n):
        rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
        vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
        rn = np.sqrt(rx * rx + ry * ry + rz * rz)
        hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
        hn = np.sqrt(hx * hx + hy * hy + hz * hz)
        qx, qy, qz = rx / rn, ry / rn, rz / rn
        wx, wy, wz = hx / hn, hy / hn, hz / hn
        sx, sy, sz = wy * qz - wz * qy, wz * qx - wx * qz, wx * qy - wy * qx
        about_normal = hn / (rn * rn)
        about_radius = rn * (acc[i, 0] * wx + acc[i, 1] * wy + acc[i, 2] * wz) / hn
        if frame == 0:
            rows[0, 0], rows[0, 1], rows[0, 2] = sx, sy, sz
            rows[1, 0], rows[1, 1], rows[1, 2] = -wx, -wy, -wz
            rows[2, 0], rows[2, 1], rows[2, 2] = -qx, -qy, -qz
            wl[0], wl[1], wl[2] = 0.0, -about_normal, -about_radius
        else:
            rows[0, 0], rows[0, 1], rows[0, 2] = qx, qy, qz
            rows[1, 0], rows[1, 1], rows[1, 2] = sx, sy, sz
            rows[2, 0], rows[2, 1], rows[2, 2] = wx, wy, wz
            wl[0], wl[1], wl[2] = about_radius, 0.0, about_normal
        for a in range(3):
            for b in range(3):
                m[a, b] = (
                    offset[a, 0] * rows[0, b]
                    + offset[a, 1] * rows[1, b]
                    + offset[a, 2] * rows[2, b]
                )
            w[i, a] = offset[a, 0] * wl[0] + offset[a, 1] * wl[1] + offset[a, 2] * wl[2]
        quaternion_from_rows(m, i, q)
    return q, w


__all__ = [
    'continuous_nan',
    'euler_123_attitude',
    'harmonic_tables',
    'hermite_eval',
    'lagrange_eval',
    'local_orbital',
    'quaternion_from_rows',
    'slerp_eval',
    'spin_about_z',
]
