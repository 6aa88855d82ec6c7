"""The MEKF's step loop and the RTS recursion, compiled with numba.

The same equations as ``attitude_filter``'s ``_propagate`` and ``_update`` with the models of
``filter_measurements`` (which ``tests/`` checks against filterpy and finite differences) and
``attitude_smoother``, without Python's per-step overhead (a few
microseconds per step instead of a few hundred). Compiled once and cached (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.kernel_copies import put1, put2


@njit(cache=True)
def _qmul(a, b):
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    out = np.empty(4)
    out[0] = aw * bx + bw * ax + ay * bz - az * by
    out[1] = aw * by + bw * ay + az * bx - ax * bz
    out[2] = aw * bz + bw * az + ax * by - ay * bx
    out[3] = aw * bw - ax * bx - ay * by - az * bz
    return out


@njit(cache=True)
def _qexp(rv):
    angle = np.sqrt(rv[0] ** 2 + rv[1] ** 2 + rv[2] ** 2)
    out = np.empty(4)
    k = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
    out[0], out[1], out[2] = rv[0] * k, rv[1] * k, rv[2] * k
    out[3] = np.cos(0.5 * angle)
    return out


@njit(cache=True)
def _qmat(q):
    x, y, z, w = q[0], q[1], q[2], q[3]
    m = np.empty((3, 3))
    m[0, 0] = 1 - 2 * (y * y + z * z)
    m[0, 1] = 2 * (x * y - z * w)
    m[0, 2] = 2 * (x * z + y * w)
    m[1, 0] = 2 * (x * y + z * w)
    m[1, 1] = 1 - 2 * (x * x + z * z)
    m[1, 2] = 2 * (y * z - x * w)
    m[2, 0] = 2 * (x * z - y * w)
    m[2, 1] = 2 * (y * z + x * w)
    m[2, 2] = 1 - 2 * (x * x + y * y)
    return m


@njit(cache=True)
def _rotvec(e):
    """The minimal rotation vector of a unit quaternion."""
    if e[3] < 0:
        e = -e
    sn = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
    f = 2.0 if sn < 1e-12 else 2.0 * np.arctan2(sn, e[3]) / sn
    out = np.empty(3)
    out[0], out[1], out[2] = e[0] * f, e[1] * f, e[2] * f
    return out


@njit(cache=True)
def _cross_row(g, u):
    """gᵀ [u]× (the row that maps δθ to g·δu for δu = [u]× δθ)."""
    out = np.empty(3)
    out[0] = g[1] * u[2] - g[2] * u[1]
    out[1] = g[2] * u[0] - g[0] * u[2]
    out[2] = g[0] * u[1] - g[1] * u[0]
    return out


@njit(cache=True)
def _conj(q):
    """The conjugate of a scalar-last quaternion, a new array."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


@njit(cache=True)
def gyro_correction(c, n_scale):
    """A = (I + S + M)⁻¹ of the gyro model ω_m = (I + S + M) ω + b; see ``gyro_calibration``."""
    a = np.eye(3)
    if c.shape[0] == 3:
        return a
    off = 3
    if n_scale:
        for i in range(3):
            a[i, i] += c[off + i]
        off += 3
    if c.shape[0] > off:
        col = 0
        for i in range(3):
            for j in range(3):
                if i != j:
                    a[i, j] += c[off + col]
                    col += 1
    return np.ascontiguousarray(np.linalg.inv(a))


@njit(cache=True)
def calibration_jacobian(w, c, n_scale):
    """[I | diag(ω) | W(ω)]: how the rate error depends on δb, δs, δm (3 × (nx − 3))."""
    nc = c.shape[0]
    out = np.zeros((3, nc))
    for i in range(3):
        out[i, i] = 1.0
    off = 3
    if n_scale:
        for i in range(3):
            out[i, off + i] = w[i]
        off += 3
    if nc > off:
        col = 0
        for i in range(3):
            for j in range(3):
                if i != j:
                    out[i, off + col] = w[j]  # δM[i, j] ω_j
                    col += 1
    return out


@njit(cache=True)
def mekf_segment(
    k0, k_end, t_ns, dts, gyro, kind, z, refs, cov, planes, usable, heading_only, vertical,
    gates, g2, b2, bias_kick, attitude_kick, solvable, reinit_after_ns, t_last_ns, n_scale, q,
    c, p, out,
):  # fmt: skip
    """Run the filter over epochs [k0, k_end) or until a re-initialization is due.

    ``q, c, p`` is the state of epoch ``k0 − 1`` (the initial state when ``k0 = 0``): the
    attitude, the gyro parameters (bias, then ``n_scale`` scale factors, then misalignments
    if any) and the covariance; the arrays are those of ``attitude_filter.run_mekf`` and
    ``filter_measurements.pack``.

    Returns (the epoch where it stopped: ``k_end``, or the epoch to re-initialize at,
    propagated but not updated; the epoch of the last accepted measurement, int64 ns).
    """
    q_out, c_out, p_out, qp_out, cp_out, pp_out, phi_out, innov, nis_out, decision = out
    ns = kind.shape[0]
    nx = p.shape[0]
    eye = np.eye(nx)
    phi = np.eye(nx)
    for k in range(k0, k_end):
        if k > 0:
            dt = dts[k - 1]
            a = gyro_correction(c, n_scale)
            w = a @ (gyro[k - 1] - c[:3])
            dq = _qexp(-w * dt)
            q = _qmul(dq, q)
            q /= np.sqrt(np.sum(q * q))
            phi = np.eye(nx)
            put2(phi[:3, :3], _qmat(dq))
            # −dt (I − ½[ω]× dt) A [I | diag ω | W(ω)]: the rate error −A(δb + δS ω + δM ω)
            t = np.eye(3) * -dt
            t[0, 1], t[0, 2] = -0.5 * dt * dt * w[2], 0.5 * dt * dt * w[1]
            t[1, 0], t[1, 2] = 0.5 * dt * dt * w[2], -0.5 * dt * dt * w[0]
            t[2, 0], t[2, 1] = -0.5 * dt * dt * w[1], 0.5 * dt * dt * w[0]
            if nx == 6:
                put2(phi[:3, 3:], t)
            else:
                put2(phi[:3, 3:], (t @ a) @ calibration_jacobian(w, c, n_scale))
            qd = np.zeros((nx, nx))
            for i in range(3):
                qd[i, i] = g2 * dt + b2 * dt**3 / 3 + attitude_kick[k]
                qd[i, 3 + i] = -b2 * dt**2 / 2
                qd[3 + i, i] = -b2 * dt**2 / 2
                qd[3 + i, 3 + i] = b2 * dt + bias_kick[k]
            p = phi @ p @ phi.T + qd
        put1(qp_out[k], q)
        put1(cp_out[k], c)
        put2(pp_out[k], p)
        put2(phi_out[k], phi)
        if reinit_after_ns > 0 and solvable[k] and t_ns[k] - t_last_ns > reinit_after_ns:
            return k, t_last_ns
        for s in range(ns):
            if usable[s, k] < 0:
                continue
            if usable[s, k] == 2:
                decision[s, k] = 2
                continue
            zs = z[s, k]
            kd = kind[s]
            if kd == 1:
                m = 3
                qc = _conj(q)
                y = -_rotvec(_qmul(zs, qc))
                hm = np.zeros((3, nx))
                hm[0, 0], hm[1, 1], hm[2, 2] = 1.0, 1.0, 1.0
            elif kd == 2:
                m = 2
                u = _qmat(q) @ refs[s, k]
                y = np.empty(2)
                hm = np.zeros((2, nx))
                for j in range(2):
                    d0 = planes[s, 2 * j]
                    n0 = planes[s, 2 * j + 1]
                    cs = u[0] * d0[0] + u[1] * d0[1] + u[2] * d0[2]
                    sn = u[0] * n0[0] + u[1] * n0[1] + u[2] * n0[2]
                    da = zs[j] - np.arctan2(sn, cs)
                    y[j] = (da + np.pi) % (2 * np.pi) - np.pi
                    put1(hm[j, :3], _cross_row((cs * n0 - sn * d0) / (cs * cs + sn * sn), u))
            else:
                m = 3
                h = _qmat(q) @ refs[s, k]
                hm = np.zeros((3, nx))
                hm[0, 1], hm[0, 2] = -h[2], h[1]
                hm[1, 0], hm[1, 2] = h[2], -h[0]
                hm[2, 0], hm[2, 1] = -h[1], h[0]
                if heading_only[s]:
                    # only the rotation about the vertical (seen in body axes) is observed
                    v = _qmat(q) @ vertical
                    put2(hm[:, :3], np.ascontiguousarray(hm[:, :3]) @ np.outer(v, v))
                y = zs[:3] - h
            rm = np.ascontiguousarray(cov[s, k, :m, :m])
            ph = p @ hm.T
            smat = hm @ ph + rm
            sinv = np.linalg.inv(smat)
            nis = y @ (sinv @ y)
            put1(innov[s, k, :m], y)
            if m < 3:
                innov[s, k, m:] = 0.0
            nis_out[s, k] = nis
            if nis > gates[m - 1]:
                decision[s, k] = 1
                continue
            decision[s, k] = 0
            t_last_ns = t_ns[k]
            kg = ph @ sinv
            dx = kg @ y
            ikh = eye - kg @ hm
            p = ikh @ p @ ikh.T + kg @ rm @ kg.T
            q = _qmul(_qexp(-dx[:3]), q)
            q /= np.sqrt(np.sum(q * q))
            c = c + dx[3:]
        put1(q_out[k], q)
        put1(c_out[k], c)
        put2(p_out[k], p)
    return k_end, t_last_ns


@njit(cache=True)
def rts_loop(q_f, c_f, p_f, q_p, c_p, p_p, gains):
    """The RTS backward recursion; see ``attitude_smoother.rts_smooth``."""
    n = q_f.shape[0]
    nx = p_f.shape[1]
    q_s = q_f.copy()
    c_s = c_f.copy()
    p_s = p_f.copy()
    for k in range(n - 2, -1, -1):
        g = gains[k]
        # δθ = −rotvec(q_s(k+1) ⊗ q_p(k+1)⁻¹)
        qc = _conj(q_p[k + 1])
        d = np.empty(nx)
        put1(d[:3], -_rotvec(_qmul(q_s[k + 1], qc)))
        put1(d[3:], c_s[k + 1] - c_p[k + 1])
        dx = g @ d
        q = _qmul(_qexp(-dx[:3]), q_f[k])
        put1(q_s[k], q / np.sqrt(np.sum(q * q)))
        put1(c_s[k], c_f[k] + dx[3:])
        put2(p_s[k], p_f[k] + g @ (p_s[k + 1] - p_p[k + 1]) @ g.T)
    return q_s, c_s, p_s


__all__ = ['calibration_jacobian', 'gyro_correction', 'mekf_segment', 'rts_loop']
