"""The full family scan of one epoch, compiled: families, error functions, annex H's zeros.

``families`` builds an epoch's families in Python (a few per epoch, each a handful of numbers)
and packs each into a row (``Family.packed``); this module evaluates them at θ with their exact
θ-derivative, the third setpoint's error function f(θ) with f'(θ) (eq. 18 for a cone, eq. 21
divided by h|e| for a rate), and finds every zero of f on each interval by annex H's scan and
refinement, all in one compiled call per epoch. The arithmetic is that of ``families``,
``resolver._third_error`` and ``zeros.find_zeros`` (the numpy reference, kept for the tests),
on scalars: value and derivative carried as pairs instead of ``Dual`` arrays.

Each family is θ ↦ Q(θ) = B · C(θ) · W (``body_from_gcrf``): B the satellite frame from the
canonical one (§6.1.1; the identity for the rate family), C(θ) the moving part, W the fixed
inertial part:

- pair (§6.1.5 models 1–5): C's columns are the TRIAD of (v1(θ), v2(θ)) in the canonical
  frame, W the transpose of the inertial TRIAD of (v1_in, v2_in);
- fixed vector (model 6): C = rotation by θ about the canonical vector p, W the base attitude;
- rate pair (§6.2): C = exp(−Ω(θ) h) (Rodrigues), Ω = u + θ v, W the previous attitude.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.candidate_kernel import CONE, mat, mm, mmt
from reconstruct.kernel_copies import put2

# --- a family's row ---------------------------------------------------------------------
KIND, MODEL, BRANCH, GAMMA, MU1, MU2, ALPHA = range(7)
B0, W0, P0, V0, H = 7, 16, 25, 28, 31
#: a pair family's sines and cosines, packed once (they are constants along θ)
SG, CG, SM1, CM1, SM2, CM2, CAL, TM2 = range(32, 40)
FAMILY_ROW = 40
PAIR, FIXED, RATE = 0, 1, 2
MODELS = ('general', 'continuation_0', 'continuation_0_right', 'continuation_pi',
          'continuation_pi_right')  # fmt: skip

_OPTS = {'cache': True, 'error_model': 'numpy'}


# --- value-and-derivative arithmetic (as ``dual``) ------------------------------------------
@njit(**_OPTS)
def _div(av, ad, bv, bd):
    return av / bv, (ad * bv - av * bd) / (bv * bv)


@njit(**_OPTS)
def _sqrt(v, d):
    r = np.sqrt(max(v, 0.0))
    if r > 0.0:
        return r, d / (2.0 * r)
    return r, np.inf * np.sign(d)


@njit(**_OPTS)
def _arccos(v, d):
    c = min(max(v, -1.0), 1.0)
    return np.arccos(c), -d / np.sqrt(1.0 - c * c)


@njit(**_OPTS)
def _arcsin(v, d):
    c = min(max(v, -1.0), 1.0)
    return np.arcsin(c), d / np.sqrt(1.0 - c * c)


@njit(**_OPTS)
def _atan2(yv, yd, xv, xd):
    return np.arctan2(yv, xv), (xv * yd - yv * xd) / (xv * xv + yv * yv)


@njit(**_OPTS)
def _angle_over_sine(sv, sd, cv, cd):
    """atan2(√s, c)/√s and its derivative (``dual.angle_over_sine``)."""
    r = np.sqrt(max(sv, 0.0))
    if r < 1e-6:
        value = 1.0 / cv - sv / (3.0 * cv**3)
        ds = -1.0 / (3.0 * cv**3)
        dc = -1.0 / cv**2 + sv / cv**4
    else:
        a = np.arctan2(r, cv)
        value = a / r
        ds = (cv / (sv + cv * cv) - a / r) / (2.0 * sv)
        dc = -1.0 / (sv + cv * cv)
    return value, ds * sd + dc * cd


# --- the families ---------------------------------------------------------------------------
@njit(**_OPTS)
def _general_phase(f, x, dx, y, dy, z, dz):
    """The cosine, sine and θ-derivative of φ = λ ± arccos(…) (general model, eqs. 2–3).

    The cosine and sine of λ = atan2(y, x) and of arccos(r) are taken algebraically (x/ρ, y/ρ;
    r, √(1 − r²)): the same φ as ``PairFamily.phi`` without four transcendental calls.
    """
    s = f[BRANCH]
    rho2 = x * x + y * y
    dlam = (x * dy - y * dx) / rho2
    if rho2 > 0.0:
        rho = np.sqrt(rho2)
        cl, sl = x / rho, y / rho
    else:
        cl, sl = 1.0, 0.0  # atan2(0, 0) = 0
    q, dq = _sqrt(1.0 - z * z, -(2.0 * z * dz))
    fr, dfr = _div(f[CAL] - z * f[CM2], -dz * f[CM2], q * f[SM2], dq * f[SM2])
    c = min(max(fr, -1.0), 1.0)
    sa = np.sqrt(1.0 - c * c)
    return cl * c - sl * s * sa, sl * c + cl * s * sa, dlam + s * (-dfr / sa)


@njit(**_OPTS)
def _pair_phase(f, th, x, dx, y, dy, z, dz):
    """The cosine, sine and θ-derivative of v2's phase φ by the family's model (``PairFamily.phi``)."""
    model = int(f[MODEL])
    if model == 0:
        return _general_phase(f, x, dx, y, dy, z, dz)
    s = f[BRANCH]
    sm1, cm1, sm2, cm2, tm2 = f[SM1], f[CM1], f[SM2], f[CM2], f[TM2]
    h = th * 0.5
    sh, dsh = np.sin(h), np.cos(h) * 0.5
    ch, dch = np.cos(h), -np.sin(h) * 0.5
    if model == 1 or model == 3:  # continuations at θ = 0 and θ = π
        if model == 1:
            lam, dlam = _atan2(-ch, -dch, sh * cm1, dsh * cm1)
            e, de, k = sh, dsh, sm1 * cm2
        else:
            lam, dlam = _atan2(-sh, -dsh, ch * cm1, dch * cm1)
            e, de, k = ch, dch, -sm1 * cm2
        sq1 = sm1**2
        q, dq = _sqrt(1.0 - e * e * sq1, -((de * e + e * de) * sq1))
        fr, dfr = _div(e * k, de * k, sm2 * q, sm2 * dq)
        ac, dac = _arccos(fr, dfr)
        ph, dph = lam + s * ac, dlam + s * dac
    elif model == 2:  # continuation at θ = 0, μ1 = π/2
        tv, td = _div(sh, dsh, ch, dch)
        xv, xd = _arcsin(tv / tm2, td / tm2)
        ph, dph = (np.pi + xv, xd) if s > 0 else (-xv, -xd)
    else:  # continuation at θ = π, μ1 = π/2
        g = (np.pi - th) * 0.5
        tv, td = _div(np.sin(g), np.cos(g) * -0.5, np.cos(g), -np.sin(g) * -0.5)
        xv, xd = _arcsin(tv / tm2, td / tm2)
        ph, dph = (np.pi - xv, -xd) if s > 0 else (xv, xd)
    return np.cos(ph), np.sin(ph), dph


@njit(**_OPTS)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_OPTS)
def _dcross(a0, a1, a2, da0, da1, da2, b0, b1, b2, db0, db1, db2):
    """The derivative of a ∧ b (as ``dual.cross``: each product's two terms kept apart)."""
    return (
        (da1 * b2 + a1 * db2) - (da2 * b1 + a2 * db1),
        (da2 * b0 + a2 * db0) - (da0 * b2 + a0 * db2),
        (da0 * b1 + a0 * db1) - (da1 * b0 + a1 * db0),
    )


@njit(**_OPTS)
def _pair_frame(f, th, c, dc):
    """C(θ), dC/dθ of a pair family: the canonical TRIAD of (v1(θ), v2(θ)) as columns."""
    sg, cg, sm, cm = f[SG], f[CG], f[SM1], f[CM1]
    ct, st = np.cos(th), np.sin(th)
    x0, dx0 = sg * cm - cg * sm * ct, cg * sm * st
    x1, dx1 = -sm * st, -sm * ct
    x2, dx2 = cg * cm + sg * sm * ct, -(sg * sm * st)
    cph, sph, dph = _pair_phase(f, th, x0, dx0, x1, dx1, x2, dx2)
    s2, c2 = f[SM2], f[CM2]
    y0, dy0 = cph * s2, -sph * dph * s2
    y1, dy1 = sph * s2, cph * dph * s2
    y2, dy2 = c2, 0.0
    n0, n1, n2 = _cross(x0, x1, x2, y0, y1, y2)
    dn0, dn1, dn2 = _dcross(x0, x1, x2, dx0, dx1, dx2, y0, y1, y2, dy0, dy1, dy2)
    nn, dnn = _sqrt(n0 * n0 + n1 * n1 + n2 * n2, 2.0 * (dn0 * n0 + dn1 * n1 + dn2 * n2))
    t0, dt0 = _div(n0, dn0, nn, dnn)
    t1, dt1 = _div(n1, dn1, nn, dnn)
    t2, dt2 = _div(n2, dn2, nn, dnn)
    u0, u1, u2 = _cross(x0, x1, x2, t0, t1, t2)
    du0, du1, du2 = _dcross(x0, x1, x2, dx0, dx1, dx2, t0, t1, t2, dt0, dt1, dt2)
    c[0, 0], c[1, 0], c[2, 0] = x0, x1, x2
    c[0, 1], c[1, 1], c[2, 1] = t0, t1, t2
    c[0, 2], c[1, 2], c[2, 2] = u0, u1, u2
    dc[0, 0], dc[1, 0], dc[2, 0] = dx0, dx1, dx2
    dc[0, 1], dc[1, 1], dc[2, 1] = dt0, dt1, dt2
    dc[0, 2], dc[1, 2], dc[2, 2] = du0, du1, du2


@njit(**_OPTS)
def _fixed_frame(f, th, c, dc):
    """C(θ), dC/dθ of a fixed-vector family: the rotation by θ about p."""
    p = f[P0 : P0 + 3]
    co, si = np.cos(th), np.sin(th)
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            skew = 0.0  # [p]×[i, j]
            if i != j:
                skew = (1.0 if (j - i) % 3 == 2 else -1.0) * p[3 - i - j]
            c[i, j] = co * eye + si * skew + (1.0 - co) * p[i] * p[j]
            dc[i, j] = -si * eye + co * skew + si * p[i] * p[j]


@njit(**_OPTS)
def _rate_frame(f, th, c, dc):
    """C(θ), dC/dθ of the rate family: exp(−Ω(θ) h), Rodrigues, smooth at Ω = 0."""
    h = f[H]
    r0, r1, r2 = -h * f[P0] + th * (-h * f[V0]), -h * f[P0 + 1] + th * (-h * f[V0 + 1]), \
        -h * f[P0 + 2] + th * (-h * f[V0 + 2])  # fmt: skip
    d0, d1, d2 = -h * f[V0], -h * f[V0 + 1], -h * f[V0 + 2]
    s = r0 * r0 + r1 * r1 + r2 * r2
    ds = 2.0 * (d0 * r0 + d1 * r1 + d2 * r2)
    if s < 1e-12:
        a, da = 1.0 - s / 6.0, -ds / 6.0
        b, db = 0.5 - s / 24.0, -ds / 24.0
    else:
        x, dx = _sqrt(s + 1e-300, ds)
        a, da = _div(np.sin(x), np.cos(x) * dx, x, dx)
        b, db = _div(1.0 - np.cos(x), np.sin(x) * dx, s, ds)
    # C = I + a [ρ]× + b (ρρᵀ − s I)
    rho = (r0, r1, r2)
    drho = (d0, d1, d2)
    for i in range(3):
        for j in range(3):
            if i == j:
                k, dk, eye = 0.0, 0.0, 1.0
            else:
                m = 3 - i - j  # the third index
                sign = 1.0 if (j - i) % 3 == 2 else -1.0  # [ρ]×[i, j] = ∓ρ[m]
                k, dk, eye = sign * rho[m], sign * drho[m], 0.0
            sym = rho[i] * rho[j] - s * eye
            dsym = drho[i] * rho[j] + rho[i] * drho[j] - ds * eye
            c[i, j] = eye + a * k + b * sym
            dc[i, j] = da * k + a * dk + db * sym + b * dsym


@njit(**_OPTS)
def family_frame(f, th, c, dc):
    """Fill C(θ) and dC/dθ (3×3) for a family row."""
    kind = int(f[KIND])
    if kind == PAIR:
        _pair_frame(f, th, c, dc)
    elif kind == FIXED:
        _fixed_frame(f, th, c, dc)
    else:
        _rate_frame(f, th, c, dc)


@njit(**_OPTS)
def _chain(b, c, w, out):
    """The product b · c · w of three 3×3 matrices, into out."""
    for i in range(3):
        r0 = b[i, 0] * c[0, 0] + b[i, 1] * c[1, 0] + b[i, 2] * c[2, 0]
        r1 = b[i, 0] * c[0, 1] + b[i, 1] * c[1, 1] + b[i, 2] * c[2, 1]
        r2 = b[i, 0] * c[0, 2] + b[i, 1] * c[1, 2] + b[i, 2] * c[2, 2]
        for j in range(3):
            out[i, j] = r0 * w[0, j] + r1 * w[1, j] + r2 * w[2, j]


@njit(**_OPTS)
def family_attitude(f, th, out):
    """Q(θ) = B C(θ) W, ``body_from_gcrf`` (3×3), into ``out``."""
    c = np.empty((3, 3))
    dc = np.empty((3, 3))
    family_frame(f, th, c, dc)
    _chain(mat(f, B0), c, mat(f, W0), out)


# --- the third setpoint's error function -----------------------------------------------------
@njit(**_OPTS)
def prepare(f, g, buf):
    """Fill ``buf[9:11]`` with what the third setpoint's error needs of a family at every θ.

    A cone: W u3 and Bᵀ a3, since Q(θ) u3 · a3 = C(θ) (W u3) · (Bᵀ a3). A rate: M = Bᵀ Q_prev
    Wᵀ and Bᵀ a3, since R = Q_prev Q(θ)ᵀ = B (M C(θ)ᵀ) Bᵀ has R's trace and B times R's axial
    vector (B is a proper rotation), so the axial vector's component on a3 is that of
    M C(θ)ᵀ on Bᵀ a3.
    """
    b = mat(f, B0)
    w = mat(f, W0)
    cone = int(g[0]) == CONE
    axis = 4 if cone else 1
    for i in range(3):
        buf[10, 0, i] = b[0, i] * g[axis] + b[1, i] * g[axis + 1] + b[2, i] * g[axis + 2]
    if cone:
        for n in range(3):
            buf[9, 0, n] = w[n, 0] * g[1] + w[n, 1] * g[2] + w[n, 2] * g[3]
    else:
        put2(buf[9], mm(b.T, mmt(mat(g, 9), w)))


@njit(**_OPTS)
def third_error(f, g, th, buf):
    """f(θ) and f'(θ): the third setpoint's error along a family (``resolver._third_error``).

    ``buf`` is (11, 3, 3): scratch, and what ``prepare`` put in ``buf[9:11]``.
    """
    c, dc = buf[0], buf[1]
    family_frame(f, th, c, dc)
    ba = buf[10, 0]
    if int(g[0]) == CONE:
        # eq. 18: arccos(Q(θ) u3 · a3) − μ3
        wu = buf[9, 0]
        x = 0.0
        dx = 0.0
        for m in range(3):
            cw = c[m, 0] * wu[0] + c[m, 1] * wu[1] + c[m, 2] * wu[2]
            dcw = dc[m, 0] * wu[0] + dc[m, 1] * wu[1] + dc[m, 2] * wu[2]
            x += cw * ba[m]
            dx += dcw * ba[m]
        ac, dac = _arccos(x, dx)
        return ac - g[7], dac
    # eq. 21 over h|e|: Ω·a3 − ω3, with R = Q_prev Q(θ)ᵀ = exp(Ω h) = B (M Cᵀ) Bᵀ
    mm, rr, dr = buf[9], buf[4], buf[5]
    for i in range(3):
        for j in range(3):
            rr[i, j] = mm[i, 0] * c[j, 0] + mm[i, 1] * c[j, 1] + mm[i, 2] * c[j, 2]
            dr[i, j] = mm[i, 0] * dc[j, 0] + mm[i, 1] * dc[j, 1] + mm[i, 2] * dc[j, 2]
    tr = rr[0, 0] + rr[1, 1] + rr[2, 2]
    dtr = dr[0, 0] + dr[1, 1] + dr[2, 2]
    e0, de0 = _sqrt((tr + 1.0) * 0.25 + 1e-300, dtr * 0.25)
    ex, dex = _div(rr[2, 1] - rr[1, 2], dr[2, 1] - dr[1, 2], e0 * 4.0, de0 * 4.0)
    ey, dey = _div(rr[0, 2] - rr[2, 0], dr[0, 2] - dr[2, 0], e0 * 4.0, de0 * 4.0)
    ez, dez = _div(rr[1, 0] - rr[0, 1], dr[1, 0] - dr[0, 1], e0 * 4.0, de0 * 4.0)
    s = ex * ex + ey * ey + ez * ez
    ds = 2.0 * (dex * ex + dey * ey + dez * ez)
    k, dk = _angle_over_sine(s, ds, e0, de0)
    k, dk = k * (2.0 / g[8]), dk * (2.0 / g[8])
    p = ex * ba[0] + ey * ba[1] + ez * ba[2]
    dp = dex * ba[0] + dey * ba[1] + dez * ba[2]
    return p * k - g[7], dp * k + p * dk


# --- annex H: every zero of f on an interval ---------------------------------------------------
@njit(**_OPTS)
def _hermite_step(a, b, ya, yb, da, db):
    """One H.3.2 step: two-point inverse cubic, secant fallback, anti-stagnation (``zeros``)."""
    ya2, yb2 = ya, yb
    if abs(ya) > 10 * abs(yb):  # rebalance disproportionate ends: look for −y_b instead of 0
        ya2, yb2 = ya + yb, yb + yb
    elif abs(yb) > 10 * abs(ya):
        ya2, yb2 = ya + ya, yb + ya
    r1 = (ya2 * da + yb2 * db) / (da * db)
    r2 = (b - a) * (ya2 + yb2) / (yb2 - ya2)
    t = (a * yb2 - b * ya2 - ya2 * yb2 * (r1 - r2) / (yb2 - ya2)) / (yb2 - ya2)
    secant = (a * yb2 - b * ya2) / (yb2 - ya2)
    if not (abs(da) > 1e-15 and abs(db) > 1e-15 and np.isfinite(t) and a <= t <= b):
        t = secant
    if not (np.isfinite(t) and a <= t <= b):
        t = 0.5 * (a + b)
    m = 0.5 * (a + b)
    delta = 1e-14 * max(1.0, abs(m))
    narrow = b - a < 1000 * delta
    if t < a + delta:
        t = m if narrow else 0.999 * a + 0.001 * b
    if t > b - delta:
        t = m if narrow else 0.001 * a + 0.999 * b
    return t


@njit(**_OPTS)
def _refine(f, g, a, b, fa, da, fb, db, threshold, buf):
    """A bracketed zero, by H.3.2/H.3.3 with Brent's bisection safeguard (``zeros._refine_many``)."""
    width_before = np.inf
    width_last = b - a
    for _ in range(100):
        t = _hermite_step(a, b, fa, fb, da, db)
        slow = (b - a) > 0.5 * width_before
        if slow:
            t = 0.5 * (a + b)
        width_before = np.inf if slow else width_last
        width_last = b - a
        ft, dt = third_error(f, g, t, buf)
        if (ft < 0) == (fa < 0):
            a, fa, da = t, ft, dt
        else:
            b, fb, db = t, ft, dt
        collapsed = b - a <= 4 * np.spacing(max(1.0, abs(t)))
        if abs(ft) <= threshold or collapsed or not np.isfinite(ft):
            return t
    return 0.5 * (a + b)


@njit(**_OPTS)
def _extremum(f, g, a, b, da, db, buf):
    """A zero of f' in a bracket: Illinois regula falsi, bisection where f' is undefined."""
    side = 0
    for _ in range(80):
        t = (a * db - b * da) / (db - da)
        mid = 0.5 * (a + b)
        if not (np.isfinite(t) and a < t < b):
            t = mid
        _, fp = third_error(f, g, t, buf)
        if not np.isfinite(fp):
            t = mid
            _, fp = third_error(f, g, t, buf)
        left = (fp < 0) == (da < 0)
        if left and side == 1:
            db = 0.5 * db
        if not left and side == -1:
            da = 0.5 * da
        if left:
            a, da = t, fp
        else:
            b, db = t, fp
        side = 1 if left else -1
        if abs(fp) < 1e-13 or b - a <= 1e-10 * max(1.0, abs(t)) or not np.isfinite(fp):
            return t
    return 0.5 * (a + b)


@njit(**_OPTS)
def _scan_points(f, g, lo, hi, n, buf):
    """The error and its slope at n evenly spaced points (infinite slopes made one-sided)."""
    t = np.empty(n)
    for i in range(n):
        t[i] = lo + i * ((hi - lo) / (n - 1))
    t[n - 1] = hi
    fv = np.empty(n)
    fp = np.empty(n)
    for i in range(n):
        fv[i], fp[i] = third_error(f, g, t[i], buf)
    delta = 1e-7 * (hi - lo) / (n - 1)
    for i in range(n):
        # where branches of a family meet the derivative is infinite: its sign counts
        if not np.isfinite(fp[i]) and np.isfinite(fv[i]):
            inward = -delta if t[i] >= hi else delta
            f_in, _ = third_error(f, g, t[i] + inward, buf)
            slope = (f_in - fv[i]) / inward
            if np.isfinite(slope):
                fp[i] = slope * 1e6
    return t, fv, fp


@njit(**_OPTS)
def zeros_on(f, g, lo, hi, threshold, step, buf):
    """Every zero of the third setpoint's error on [lo, hi] along family f (``zeros.find_zeros``)."""
    if not hi > lo:
        return np.empty(0)
    n = max(2, int(np.ceil((hi - lo) / step)) + 1)
    prepare(f, g, buf)
    t, fv, fp = _scan_points(f, g, lo, hi, n, buf)
    found = np.empty(3 * n)
    k = 0
    for i in range(n):
        if np.isfinite(fv[i]) and abs(fv[i]) <= threshold:
            found[k] = t[i]
            k += 1
    for i in range(n - 1):
        a, b, fa, fb, da, db = t[i], t[i + 1], fv[i], fv[i + 1], fp[i], fp[i + 1]
        if not (np.isfinite(fa) and np.isfinite(fb)):
            continue
        ext = np.isfinite(da) and np.isfinite(db) and da * db < 0
        if not ext:
            if fa * fb < 0:
                found[k] = _refine(f, g, a, b, fa, da, fb, db, threshold, buf)
                k += 1
            continue
        # H.2.1: one extremum with ends of opposite signs holds exactly one zero; a maximum
        # with both ends negative, or a minimum with both positive, may hold two
        if fa * fb < 0:
            found[k] = _refine(f, g, a, b, fa, da, fb, db, threshold, buf)
            k += 1
            continue
        is_min = da < 0
        if not ((is_min and fa > 0 and fb > 0) or (not is_min and fa < 0 and fb < 0)):
            continue
        m = _extremum(f, g, a, b, da, db, buf)
        fm, fpm = third_error(f, g, m, buf)
        if abs(fm) <= threshold:  # a double zero (tangency)
            found[k] = m
            k += 1
            continue
        if fa * fm < 0:
            found[k] = _refine(f, g, a, m, fa, da, fm, fpm, threshold, buf)
            k += 1
        if fm * fb < 0:
            found[k] = _refine(f, g, m, b, fm, fpm, fb, db, threshold, buf)
            k += 1
    for i in range(1, k):  # insertion sort: a few zeros per interval
        z = found[i]
        j = i - 1
        while j >= 0 and found[j] > z:
            found[j + 1] = found[j]
            j -= 1
        found[j + 1] = z
    found = found[:k]
    out = np.empty(k)
    j = 0
    for z in found:
        if not np.isfinite(z):
            continue
        if j == 0 or z - out[j - 1] > 1e-9 * max(1.0, abs(z)):
            out[j] = z
            j += 1
    return out[:j]


@njit(**_OPTS)
def scan_families(families, intervals, g, threshold):
    """Every zero of every family's intervals, and the attitude there.

    Args:
        families: (F, FAMILY_ROW) packed families.
        intervals: (I, 4): family index, lo, hi, scan step.
        g: The third setpoint's row (THIRD_ROW).
        threshold: Convergence on |f|.

    Returns:
        θ of each zero (K,), its family index (K,), ``body_from_gcrf`` there (K, 3, 3).
    """
    buf = np.empty((11, 3, 3))
    thetas = []
    owners = []
    for r in range(intervals.shape[0]):
        fam = int(intervals[r, 0])
        z = zeros_on(
            families[fam], g, intervals[r, 1], intervals[r, 2], threshold, intervals[r, 3], buf
        )
        for th in z:
            thetas.append(th)
            owners.append(fam)
    k = len(thetas)
    theta = np.empty(k)
    owner = np.empty(k, dtype=np.int64)
    att = np.empty((k, 3, 3))
    for i in range(k):
        theta[i], owner[i] = thetas[i], owners[i]
        family_attitude(families[owner[i]], theta[i], att[i])
    return theta, owner, att


__all__ = [
    'FAMILY_ROW', 'MODELS', 'family_attitude', 'family_frame', 'prepare', 'scan_families',
    'third_error', 'zeros_on',
]  # fmt: skip
