"""The MEKF's step loop and the RTS recursion, compiled with numba.

The same equations as ``attitude_filter``'s ``_propagate`` and ``_update`` with the models of
``filter_measurements`` (which ``tests/`` checks against filterpy and finite differences) and
``attitude_smoother``, without Python's per-step overhead (a few
microseconds per step instead of a few hundred). Compiled once and cached (``cache=True``).

The helpers write into arrays they are given (``out``, scratch allocated once per segment):
a step allocating its small vectors spent about a third of its time in the allocator.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.kernel_copies import put1, put2


@njit(cache=True)
def _qmul(a, b, out):
    """``out`` = a ⊗ b (scalar last); ``out`` may be ``a`` or ``b``: both are read first."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    out[0] = aw * bx + bw * ax + ay * bz - az * by
    out[1] = aw * by + bw * ay + az * bx - ax * bz
    out[2] = aw * bz + bw * az + ax * by - ay * bx
    out[3] = aw * bw - ax * bx - ay * by - az * bz


@njit(cache=True)
def _qexp(rv, out):
    """``out`` = the unit quaternion of the rotation vector ``rv`` (rad)."""
    angle = np.sqrt(rv[0] ** 2 + rv[1] ** 2 + rv[2] ** 2)
    k = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
    out[0], out[1], out[2] = rv[0] * k, rv[1] * k, rv[2] * k
    out[3] = np.cos(0.5 * angle)


@njit(cache=True)
def _qmat(q, m):
    """``m[:3, :3]`` = the rotation matrix of the unit quaternion ``q``."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    m[0, 0] = 1 - 2 * (y * y + z * z)
    m[0, 1] = 2 * (x * y - z * w)
    m[0, 2] = 2 * (x * z + y * w)
    m[1, 0] = 2 * (x * y + z * w)
    m[1, 1] = 1 - 2 * (x * x + z * z)
    m[1, 2] = 2 * (y * z - x * w)
    m[2, 0] = 2 * (x * z - y * w)
    m[2, 1] = 2 * (y * z + x * w)
    m[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def _rotvec(e, out):
    """``out`` = the minimal rotation vector of the unit quaternion ``e``."""
    x, y, z, w = e[0], e[1], e[2], e[3]
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    sn = np.sqrt(x**2 + y**2 + z**2)
    f = 2.0 if sn < 1e-12 else 2.0 * np.arctan2(sn, w) / sn
    out[0], out[1], out[2] = x * f, y * f, z * f


@njit(cache=True)
def _conj(q, out):
    """``out`` = the conjugate of the scalar-last quaternion ``q``."""
    out[0], out[1], out[2], out[3] = -q[0], -q[1], -q[2], q[3]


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
    out = np.empty((3, 3))
    _inverse(a, 3, out)
    return out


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
def _matvec(a, v, out):
    """``out`` = a v for a 3×3 matrix and a 3-vector."""
    for i in range(3):
        out[i] = a[i, 0] * v[0] + a[i, 1] * v[1] + a[i, 2] * v[2]


@njit(cache=True)
def _dot(a, b, out):
    """``out`` = a · b in loops (numba's np.dot compiles, per layout, in seconds)."""
    n, m, r = a.shape[0], a.shape[1], b.shape[1]
    for i in range(n):
        for j in range(r):
            out[i, j] = 0.0
    for i in range(n):
        for k in range(m):
            aik = a[i, k]
            for j in range(r):
                out[i, j] += aik * b[k, j]


@njit(cache=True)
def _inverse(s, m, out):
    """``out[:m, :m]`` = the inverse of ``s[:m, :m]``, m ≤ 3 (an innovation covariance).

    By the adjugate.
    """
    if m == 1:
        out[0, 0] = 1.0 / s[0, 0]
    elif m == 2:
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
        out[0, 0], out[0, 1] = s[1, 1] / det, -s[0, 1] / det
        out[1, 0], out[1, 1] = -s[1, 0] / det, s[0, 0] / det
    else:
        for i in range(3):
            for j in range(3):
                # cofactor C[j, i] of the transposed position: the adjugate
                i1, i2 = (j + 1) % 3, (j + 2) % 3
                j1, j2 = (i + 1) % 3, (i + 2) % 3
                out[i, j] = s[i1, j1] * s[i2, j2] - s[i1, j2] * s[i2, j1]
        det = s[0, 0] * out[0, 0] + s[0, 1] * out[1, 0] + s[0, 2] * out[2, 0]
        for i in range(3):
            for j in range(3):
                out[i, j] /= det


@njit(cache=True)
def _transition(q, c, gyro_prev, dt, n_scale, phi, identity, v3, w3, dq, t):
    """One gyro step: the attitude ``q`` propagated in place, Φ = [[R, T], [0, I]] in ``phi``.

    R rotates the attitude error with the step; T = −dt (I − ½[ω]× dt) A [I | diag ω | W(ω)]:
    the rate error −A(δb + δS ω + δM ω) integrated over the step. ``identity`` is I (3 × 3),
    A without calibration; ``v3``, ``w3``, ``dq`` and ``t`` (3 × 3) are scratch.
    """
    nx = phi.shape[0]
    a = identity if c.shape[0] == 3 else gyro_correction(c, n_scale)
    for i in range(3):
        v3[i] = gyro_prev[i] - c[i]
    _matvec(a, v3, w3)
    w = w3
    for i in range(3):
        v3[i] = -w[i] * dt
    _qexp(v3, dq)
    _qmul(dq, q, q)
    norm = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for i in range(4):
        q[i] /= norm
    for i in range(3):  # Φ's lower rows stay the identity's
        for j in range(nx):
            phi[i, j] = 0.0
    _qmat(dq, phi)
    h2 = 0.5 * dt * dt
    t[0, 0], t[1, 1], t[2, 2] = -dt, -dt, -dt
    t[0, 1], t[0, 2] = -h2 * w[2], h2 * w[1]
    t[1, 0], t[1, 2] = h2 * w[2], -h2 * w[0]
    t[2, 0], t[2, 1] = -h2 * w[1], h2 * w[0]
    if nx == 6:
        for i in range(3):
            for j in range(3):
                phi[i, 3 + j] = t[i, j]
    else:  # with the gyro's calibration (allocating: the less common filter)
        ta, tj = np.empty((3, 3)), np.empty((3, nx - 3))
        _dot(t, a, ta)
        _dot(ta, calibration_jacobian(w, c, n_scale), tj)
        put2(phi[:3, 3:], tj)


@njit(cache=True)
def _propagate_covariance(p, phi, z, out, q_att, q_cross, q_bias):
    """``out`` = Φ P Φᵀ + Q_d for Φ = [[R, T], [0, I]], in O(3 nx²) (``z``: 3 × nx scratch).

    With Z = Φ[:3] P: the attitude block is Z Φ[:3]ᵀ, the attitude-parameter blocks are Z[:, 3:]
    and its transpose, the parameter block is P's. Q_d: ``q_att`` on the attitude diagonal,
    ``q_cross`` between attitude and bias, ``q_bias`` on the bias diagonal.
    """
    nx = p.shape[0]
    for i in range(3):
        for j in range(nx):
            z[i, j] = 0.0
        for m in range(nx):
            f = phi[i, m]
            if f != 0.0:
                for j in range(nx):
                    z[i, j] += f * p[m, j]
    for i in range(3, nx):
        for j in range(3, nx):
            out[i, j] = p[i, j]
    for i in range(3):
        for j in range(i, 3):  # (the attitude block mirrored, as the update's)
            acc = 0.0
            for m in range(nx):
                acc += z[i, m] * phi[j, m]
            out[i, j] = acc
            out[j, i] = acc
        for j in range(3, nx):
            out[i, j] = z[i, j]
            out[j, i] = z[i, j]
    for i in range(3):
        out[i, i] += q_att
        out[i, 3 + i] += q_cross
        out[3 + i, i] += q_cross
        out[3 + i, 3 + i] += q_bias


@njit(cache=True)
def _observation(kd, zs, q, ref, d_planes, heading, vertical, y, h, r33, h2, u3, v3):
    """The innovation y (m) and the attitude columns h (m × 3) of one sensor's reading; m.

    Kinds: 1 an attitude quaternion, 2 a dihedral pair (two angles about planes), else a
    vector; H = [h | 0]: a reading depends on the attitude error alone. ``y`` (3) and ``h``
    (3 × 3) take the first m rows; ``r33``, ``h2``, ``u3`` and ``v3`` are scratch.
    """
    if kd == 1:
        qc = r33[0]  # a row of the scratch as 4 values: r33 is 3 × 4 here
        _conj(q, qc)
        _qmul(zs, qc, qc)
        _rotvec(qc, y)
        for i in range(3):
            y[i] = -y[i]
            for j in range(3):
                h[i, j] = 1.0 if i == j else 0.0
        return 3
    _qmat(q, r33)
    _matvec(r33, ref, u3)
    u = u3
    if kd == 2:
        g = v3
        for j in range(2):
            d0 = d_planes[2 * j]
            n0 = d_planes[2 * j + 1]
            cs = u[0] * d0[0] + u[1] * d0[1] + u[2] * d0[2]
            sn = u[0] * n0[0] + u[1] * n0[1] + u[2] * n0[2]
            da = zs[j] - np.arctan2(sn, cs)
            y[j] = (da + np.pi) % (2 * np.pi) - np.pi
            for i in range(3):
                g[i] = (cs * n0[i] - sn * d0[i]) / (cs * cs + sn * sn)
            # gᵀ [u]× (the row that maps δθ to g·δu for δu = [u]× δθ)
            h[j, 0] = g[1] * u[2] - g[2] * u[1]
            h[j, 1] = g[2] * u[0] - g[0] * u[2]
            h[j, 2] = g[0] * u[1] - g[1] * u[0]
        return 2
    h[0, 0], h[1, 1], h[2, 2] = 0.0, 0.0, 0.0
    h[0, 1], h[0, 2] = -u[2], u[1]
    h[1, 0], h[1, 2] = u[2], -u[0]
    h[2, 0], h[2, 1] = -u[1], u[0]
    if heading:
        # only the rotation about the vertical (seen in body axes) is observed
        _matvec(r33, vertical, v3)
        v = v3
        for i in range(3):
            for j in range(3):
                h2[i, j] = v[i] * v[j]
        _dot(h, h2, r33)  # the product in the scratch's first three columns
        for i in range(3):
            for j in range(3):
                h[i, j] = r33[i, j]
    for i in range(3):
        y[i] = zs[i] - u[i]
    return 3


@njit(cache=True)
def _update(p, h, y, m, rm, gate, ph, hp, a, kg, dx, smat, sinv):
    """The gated update of one reading, P in place; returns (NIS, accepted), δx in ``dx``.

    H = [h | 0] (m × nx, the first m rows of ``h`` and ``y``): every product below is
    O(m nx²). The covariance takes Joseph's form (I − K H) P (I − K H)ᵀ + K R Kᵀ. ``ph``
    (nx × 3), ``hp`` (3 × nx), ``a`` (nx × nx), ``kg`` (nx × 3), ``smat`` and ``sinv`` (3 × 3)
    are scratch.
    """
    nx = p.shape[0]
    for i in range(nx):  # P Hᵀ
        for r in range(m):
            ph[i, r] = p[i, 0] * h[r, 0] + p[i, 1] * h[r, 1] + p[i, 2] * h[r, 2]
    for r in range(m):  # H P Hᵀ + R
        for c in range(m):
            smat[r, c] = rm[r, c] + h[r, 0] * ph[0, c] + h[r, 1] * ph[1, c] + h[r, 2] * ph[2, c]
    _inverse(smat, m, sinv)
    nis = 0.0
    for r in range(m):
        for c in range(m):
            nis += y[r] * sinv[r, c] * y[c]
    if nis > gate:
        return nis, False
    for i in range(nx):  # K = P Hᵀ S⁻¹, δx = K y
        dx[i] = 0.0
        for c in range(m):
            acc = 0.0
            for r in range(m):
                acc += ph[i, r] * sinv[r, c]
            kg[i, c] = acc
            dx[i] += acc * y[c]
    for r in range(m):  # H P
        for j in range(nx):
            hp[r, j] = h[r, 0] * p[0, j] + h[r, 1] * p[1, j] + h[r, 2] * p[2, j]
    for i in range(nx):  # A = (I − K H) P
        for j in range(nx):
            acc = p[i, j]
            for r in range(m):
                acc -= kg[i, r] * hp[r, j]
            a[i, j] = acc
    for i in range(nx):  # A Hᵀ − K R, into ph (P Hᵀ is no longer needed)
        for r in range(m):
            acc = a[i, 0] * h[r, 0] + a[i, 1] * h[r, 1] + a[i, 2] * h[r, 2]
            for c in range(m):
                acc -= kg[i, c] * rm[c, r]
            ph[i, r] = acc
    # P = A − (A Hᵀ − K R) Kᵀ, one triangle mirrored: the form is symmetric but its rounding
    # is not, and an asymmetry left in P grows where P is nearly singular (a diverging filter)
    for i in range(nx):
        for j in range(i, nx):
            acc = a[i, j]
            for r in range(m):
                acc -= ph[i, r] * kg[j, r]
            p[i, j] = acc
            p[j, i] = acc
    return nis, True


@njit(cache=True)
def _corrected(q, c, dx, v3, dq):
    """The state corrected by δx in place: q ← exp(−δθ) q (normalized), c ← c + δc.

    ``v3`` and ``dq`` are scratch.
    """
    for i in range(3):
        v3[i] = -dx[i]
    _qexp(v3, dq)
    _qmul(dq, q, q)
    norm = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for i in range(4):
        q[i] /= norm
    for i in range(c.shape[0]):
        c[i] = c[i] + dx[3 + i]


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
    ``filter_measurements.pack`` (not written to: the state is copied).

    Returns (the epoch where it stopped: ``k_end``, or the epoch to re-initialize at,
    propagated but not updated; the epoch of the last accepted measurement, int64 ns).
    """
    q_out, c_out, p_out, qp_out, cp_out, pp_out, phi_out, innov, nis_out, decision = out
    ns = kind.shape[0]
    nx = p.shape[0]
    phi = np.eye(nx)
    # the state, and the step's scratch, allocated once: the covariance and its next value
    # swap buffers
    q, c, p = q.copy(), c.copy(), p.copy()
    p_next = np.empty((nx, nx))
    zp = np.empty((3, nx))
    ph, hp, a, kg, dx = np.empty((nx, 3)), np.empty((3, nx)), np.empty((nx, nx)), \
        np.empty((nx, 3)), np.empty(nx)  # fmt: skip
    identity, y, h = np.eye(3), np.empty(3), np.empty((3, 3))
    r34, h2, smat, sinv = np.empty((3, 4)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    v3, w3, u3, dq, t33 = np.empty(3), np.empty(3), np.empty(3), np.empty(4), np.empty((3, 3))
    for k in range(k0, k_end):
        if k > 0:
            dt = dts[k - 1]
            _transition(q, c, gyro[k - 1], dt, n_scale, phi, identity, v3, w3, dq, t33)
            _propagate_covariance(
                p, phi, zp, p_next, g2 * dt + b2 * dt**3 / 3 + attitude_kick[k], -b2 * dt**2 / 2,
                b2 * dt + bias_kick[k],
            )  # fmt: skip
            p, p_next = p_next, p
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
            m = _observation(
                kind[s], z[s, k], q, refs[s, k], planes[s], heading_only[s], vertical, y, h,
                r34, h2, u3, v3,
            )  # fmt: skip
            nis, accepted = _update(
                p, h, y, m, cov[s, k], gates[m - 1], ph, hp, a, kg, dx, smat, sinv
            )
            for i in range(3):
                innov[s, k, i] = y[i] if i < m else 0.0
            nis_out[s, k] = nis
            if not accepted:
                decision[s, k] = 1
                continue
            decision[s, k] = 0
            t_last_ns = t_ns[k]
            _corrected(q, c, dx, v3, dq)
        put1(q_out[k], q)
        put1(c_out[k], c)
        put2(p_out[k], p)
    return k_end, t_last_ns


@njit(cache=True)
def _smoother_gain(p_f, phi, p_p, g, b, lu):
    """``g`` = P_f Φᵀ P_p⁻¹, the RTS gain, from Gᵀ = P_p⁻¹ (Φ P_f); False if P_p is singular.

    P_p by LU with partial pivoting (as LAPACK's ``gesv``, unblocked: nx ≤ 15); ``b`` and
    ``lu`` (nx × nx) are scratch. The gain's transpose is solved column by column into ``b``.
    """
    nx = p_f.shape[0]
    for i in range(nx):  # b = Φ P_f, lu = P_p
        for j in range(nx):
            acc = 0.0
            for m in range(nx):
                acc += phi[i, m] * p_f[m, j]
            b[i, j] = acc
            lu[i, j] = p_p[i, j]
    for col in range(nx):  # eliminate, the same row swaps on b
        piv = col
        for r in range(col + 1, nx):
            if abs(lu[r, col]) > abs(lu[piv, col]):
                piv = r
        if lu[piv, col] == 0.0:
            return False
        if piv != col:
            for j in range(nx):
                lu[col, j], lu[piv, j] = lu[piv, j], lu[col, j]
                b[col, j], b[piv, j] = b[piv, j], b[col, j]
        for r in range(col + 1, nx):
            f = lu[r, col] / lu[col, col]
            if f != 0.0:
                for j in range(col + 1, nx):
                    lu[r, j] -= f * lu[col, j]
                for j in range(nx):
                    b[r, j] -= f * b[col, j]
    for r in range(nx - 1, -1, -1):  # back-substitute: b = P_p⁻¹ Φ P_f = Gᵀ
        for j in range(nx):
            acc = b[r, j]
            for m in range(r + 1, nx):
                acc -= lu[r, m] * b[m, j]
            b[r, j] = acc / lu[r, r]
    for i in range(nx):
        for j in range(nx):
            g[i, j] = b[j, i]
    return True


@njit(cache=True)
def rts_loop(q_f, c_f, p_f, q_p, c_p, p_p, phi):
    """The RTS backward recursion; see ``attitude_smoother.rts_smooth``.

    Returns the smoothed attitude, parameters and covariance, and −1, or the epoch whose
    predicted covariance is singular (the pass smoothed after it only).
    """
    n = q_f.shape[0]
    nx = p_f.shape[1]
    q_s = q_f.copy()
    c_s = c_f.copy()
    p_s = p_f.copy()
    d, dx = np.empty(nx), np.empty(nx)
    g, diff, gd, lu = np.empty((nx, nx)), np.empty((nx, nx)), np.empty((nx, nx)), \
        np.empty((nx, nx))  # fmt: skip
    qc, rv, v3, dq = np.empty(4), np.empty(3), np.empty(3), np.empty(4)
    for k in range(n - 2, -1, -1):
        # C_k = P_f(k) Φ_{k+1}ᵀ P_p(k+1)⁻¹ (diff is scratch here)
        if not _smoother_gain(p_f[k], phi[k + 1], p_p[k + 1], g, diff, lu):
            return q_s, c_s, p_s, k + 1
        # δθ = −rotvec(q_s(k+1) ⊗ q_p(k+1)⁻¹)
        _conj(q_p[k + 1], qc)
        _qmul(q_s[k + 1], qc, qc)
        _rotvec(qc, rv)
        for i in range(3):
            d[i] = -rv[i]
        for i in range(3, nx):
            d[i] = c_s[k + 1, i - 3] - c_p[k + 1, i - 3]
        for i in range(nx):
            dx[i] = 0.0
            for j in range(nx):
                dx[i] += g[i, j] * d[j]
        # the row k of the smoothed pass is still the filtered one: corrected in place
        _corrected(q_s[k], c_s[k], dx, v3, dq)
        # P_s(k) = P_f(k) + G (P_s(k+1) − P_p(k+1)) Gᵀ
        for i in range(nx):
            for j in range(nx):
                diff[i, j] = p_s[k + 1, i, j] - p_p[k + 1, i, j]
        _dot(g, diff, gd)
        for i in range(nx):
            for j in range(nx):
                acc = p_f[k, i, j]
                for m in range(nx):
                    acc += gd[i, m] * g[j, m]
                p_s[k, i, j] = acc
    return q_s, c_s, p_s, -1


__all__ = ['calibration_jacobian', 'gyro_correction', 'mekf_segment', 'rts_loop']
