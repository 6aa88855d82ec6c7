"""Bois's analytic theory of a slow, strongly perturbed rotation (Hipparcos), orders 1 and 2.

The body turns about its C axis at ω under torques that depend on the spin angle γ only,
N = (K + Σ pᵢ sin iγ + qᵢ cos iγ, K' + Σ rᵢ sin iγ + tᵢ cos iγ, Σ uᵢ sin iγ + vᵢ cos iγ)
(body axes, N·m; Bois eq. 23). The attitude is the 1-2-3 sequence (α, β, γ) of the body
with respect to a fixed frame OXYZ (``body_from_oxyz = R3(γ)R2(β)R1(α)``, passive, i.e. scipy
``from_euler('XYZ', [α, β, γ]).inv()``), expanded as α = εα₁ + ε²α₂, γ = γ₀ + εγ₁ + ε²γ₂ with
γ₀ = ω(t − t₀) + γ̄₀ (the bookkeeping ε is 1 here: the coefficients are in N·m).

Order 1 is the thesis's closed form (28)–(30), with the notes' erratum (cos kγ₀ for the
c-coefficients). Order 2 follows the thesis's method: the second-order equations (38)–(40)
(verified in the notes) have the first-order operator on the left, so their right-hand sides,
products of first-order series, are computed on a γ₀ grid and Fourier-analysed (the thesis did
its products numerically too), then solved with the same coefficient algorithm (29) for α₂,
β₂, and by direct double integration (including the Poisson term t·α̈₁* from β₁'s secular part)
for γ₂. The free constant n_γ1 enters as the renormalized rate ω + n_γ1 (the notes' §4.7: the
whole n_γ1 part of order 2 is that renormalization). The solution is the forced one: its rates
at t₀ are outputs (Bois (93), (95)), not inputs.

Inertia: the thesis does not give A and B; C ≈ 341 kg·m² follows from its secular rates
(notes §2.6). ``HIPPARCOS_TORQUE`` is its equation (92).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_kernels import euler_123_attitude, harmonic_tables
from replay.prediction.attitude_provider import AttitudeState, make_continuous_nan
from sensors.quaternions import compose_xyzw

#: Hipparcos's nominal rotation: one turn in 2.13 h.
HIPPARCOS_OMEGA = 2 * np.pi / (2.13 * 3600.0)
#: C inferred from the thesis's secular rates (notes §2.6), kg·m².
HIPPARCOS_C = 341.0


@dataclass(frozen=True)
class FourierTorque:
    """Body torque as Fourier series of γ (Bois eq. 23), N·m.

    ``p[i]``, ``q[i]`` … are the coefficients of harmonic i (index 0 unused).
    """

    K: float = 0.0
    Kp: float = 0.0
    p: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    q: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    r: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    t: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    u: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    v: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))

    def torque(self, gamma: ArrayLike) -> NDArray[np.float64]:
        """(N₁, N₂, N₃) at spin angles γ, (N, 3)."""
        g = np.atleast_1d(np.asarray(gamma, dtype=np.float64))
        out = np.zeros((g.size, 3))
        out[:, 0], out[:, 1] = self.K, self.Kp
        for i in range(1, len(self.p)):
            out[:, 0] += self.p[i] * np.sin(i * g) + self.q[i] * np.cos(i * g)
        for i in range(1, len(self.r)):
            out[:, 1] += self.r[i] * np.sin(i * g) + self.t[i] * np.cos(i * g)
        for i in range(1, len(self.u)):
            out[:, 2] += self.u[i] * np.sin(i * g) + self.v[i] * np.cos(i * g)
        return out

    def scaled(self, s: float) -> FourierTorque:
        """The same model times s."""
        return FourierTorque(
            s * self.K,
            s * self.Kp,
            s * self.p,
            s * self.q,
            s * self.r,
            s * self.t,
            s * self.u,
            s * self.v,
        )


def _harmonics(pairs: dict[int, tuple[float, float]], size: int) -> tuple[NDArray, NDArray]:
    s, c = np.zeros(size), np.zeros(size)
    for i, (a, b) in pairs.items():
        s[i], c[i] = a, b
    return s, c


_p, _q = _harmonics(
    {1: (-5.442, 6.206), 2: (-0.234, -1.779), 4: (0.471, -0.126), 5: (-0.165, 0.335)}, 6
)
_r, _t = _harmonics(
    {1: (-6.218, -5.452), 2: (-1.792, 0.236), 4: (0.127, 0.474), 5: (0.314, 0.155)}, 6
)
_u, _v = _harmonics({3: (1.146, 0.765), 6: (-0.144, -0.346), 9: (-0.022, 0.111)}, 10)
#: Hipparcos radiation-pressure and gyroscope torques, Bois eq. (92), N·m (unit 1e-6 N·m).
HIPPARCOS_TORQUE = FourierTorque(
    10.6e-6, 0.0, _p * 1e-6, _q * 1e-6, _r * 1e-6, _t * 1e-6, _u * 1e-6, _v * 1e-6
)


def _S(j, x, y, A, B, C, w):
    return (x * (A + j * B - C) + y * (j * A + B - C)) / (
        2 * w * (C * C - B * C - A * C - (j + 1) * (j - 1) * A * B)
    )


def _D(j, x, y, A, B, C, w):
    return (x * (A + j * B - C) - y * (j * A + B - C)) / (
        2 * w * (C * C - B * C - A * C - (j + 1) * (j - 1) * A * B)
    )


@dataclass(frozen=True)
class Series:
    """α-, β-, γ-type solution: secular rate and harmonic coefficients (k = 1 … M).

    The angle is n (t − t₀) + Σ (s_k sin kγ₀ + c_k cos kγ₀)/(kω) − (the same sum at γ̄₀).
    """

    n: float
    s: NDArray[np.float64]
    c: NDArray[np.float64]


def first_order(
    A: float, B: float, C: float, w: float, model: FourierTorque
) -> tuple[Series, Series, Series]:
    """The first-order solution (29)–(30): the α, β and γ series."""

    def g(a, i):
        return float(a[i]) if 1 <= i < len(a) else 0.0

    m = max(len(model.p), len(model.r)) - 1
    big_m = max(m + 1, len(model.u) - 1)
    as_, ac, bs, bc = (np.zeros(big_m + 1) for _ in range(4))
    p, q, r, t = model.p, model.q, model.r, model.t
    na = _S(1, g(p, 1), g(t, 1), A, B, C, w)
    nb = -_D(1, g(q, 1), g(r, 1), A, B, C, w)
    s2 = _S(2, g(p, 2), g(t, 2), A, B, C, w)
    d2 = _D(2, g(q, 2), g(r, 2), A, B, C, w)
    as_[1] = s2 + model.Kp / (w * (A - C))
    bc[1] = s2 - model.Kp / (w * (A - C))
    ac[1] = d2 + model.K / (w * (C - B))
    bs[1] = -d2 + model.K / (w * (C - B))
    for k in range(2, m + 2):
        sp = _S(k + 1, g(p, k + 1), g(t, k + 1), A, B, C, w)
        dm = _D(-(k - 1), g(p, k - 1), g(t, k - 1), A, B, C, w)
        sm = _S(-(k - 1), g(q, k - 1), g(r, k - 1), A, B, C, w)
        dp = _D(k + 1, g(q, k + 1), g(r, k + 1), A, B, C, w)
        as_[k], bc[k] = sp - dm, sp + dm
        ac[k], bs[k] = -sm + dp, -sm - dp
    cs, cc = np.zeros(big_m + 1), np.zeros(big_m + 1)
    for k in range(1, len(model.u)):
        cs[k] = -model.u[k] / (k * w * C)
        cc[k] = -model.v[k] / (k * w * C)
    return Series(na, as_, ac), Series(nb, bs, bc), Series(0.0, cs, cc)


def _trig(gamma0: NDArray[np.float64], kmax: int) -> tuple[NDArray, NDArray]:
    """Tables of sin kγ₀ and cos kγ₀, k = 1 … kmax, (kmax, N) each (compiled recurrence)."""
    return harmonic_tables(np.ascontiguousarray(gamma0, dtype=np.float64).ravel(), kmax)


def _eval(
    series: Series, w: float, trig: tuple[NDArray, NDArray], gamma_bar: float, dt: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """(angle, rate, acceleration) of a series at γ₀ = ωΔt + γ̄₀ (trig: ``_trig(γ₀, ≥ M)``)."""
    k = np.arange(1, len(series.s))
    sk, ck = series.s[1:], series.c[1:]
    sin, cos = trig[0][: k.size], trig[1][: k.size]
    star = (sk / (k * w)) @ sin + (ck / (k * w)) @ cos
    bar = float((np.sin(k * gamma_bar) * sk + np.cos(k * gamma_bar) * ck) @ (1 / (k * w)))
    angle = series.n * dt + star - bar
    rate = series.n + sk @ cos - ck @ sin
    acc = -(sk * k * w) @ sin - (ck * k * w) @ cos
    return angle, rate, acc


def _fourier(values: NDArray[np.float64], harmonics: int) -> tuple[float, NDArray, NDArray]:
    """Constant, sine and cosine coefficients (index 1 … harmonics) of samples on a uniform γ grid."""
    n = values.size
    f = np.fft.rfft(values) / n
    const = float(f[0].real)
    s = np.zeros(harmonics + 1)
    c = np.zeros(harmonics + 1)
    s[1:] = -2 * f[1 : harmonics + 1].imag
    c[1:] = 2 * f[1 : harmonics + 1].real
    return const, s, c


@dataclass(frozen=True)
class BoisTheory:
    """The analytic attitude of orders 1 or 2 (a prediction provider).

    Attributes:
        A, B, C: Principal moments, kg·m² (C the spin axis; C > max(A, B) or C < min(A, B)).
        omega: Nominal spin rate ω, rad/s.
        model: The torque model.
        t0_ns: Epoch t₀, UTC int64 ns.
        order: 1 or 2.
        n_gamma1: The free secular constant of γ, rad/s (enters as ω + n_γ1).
        gamma_bar: γ̄₀, rad.
        gcrf_from_oxyz: Orientation of the fixed frame OXYZ.
    """

    A: float
    B: float
    C: float
    omega: float
    model: FourierTorque
    t0_ns: int = 0
    order: int = 1
    n_gamma1: float = 0.0
    gamma_bar: float = 0.0
    gcrf_from_oxyz: Rotation = field(default_factory=Rotation.identity)

    def __post_init__(self) -> None:
        if not (max(self.A, self.B) < self.C or min(self.A, self.B) > self.C):
            msg = f'Bois theory: expected C > max(A, B) or C < min(A, B), found A = {self.A}, B = {self.B}, C = {self.C}'
            raise ValueError(msg)
        if self.order not in (1, 2):
            msg = f'Bois theory: expected order 1 or 2, found {self.order}'
            raise ValueError(msg)
        w = self.omega + self.n_gamma1
        a1, b1, g1 = first_order(self.A, self.B, self.C, w, self.model)
        object.__setattr__(self, '_first', (a1, b1, g1))
        if self.order == 2:
            object.__setattr__(self, '_second', self._second_order(w, a1, b1, g1))

    def _second_order(self, w, a1, b1, g1):
        A, B, C, gb = self.A, self.B, self.C, self.gamma_bar
        n = 512
        gam = gb + 2 * np.pi * np.arange(n) / n  # one period of γ₀, from γ̄₀
        dt = (gam - gb) / w
        trig = _trig(gam, max(len(a1.s), len(b1.s), len(g1.s)))
        _, ald, aldd = _eval(a1, w, trig, gb, dt)
        be, bed, bedd = _eval(b1, w, trig, gb, dt)
        ga, gad, _ = _eval(g1, w, trig, gb, dt)
        # periodic parts (the secular n t is separated for the γ₂ Poisson term)
        be_star = be - b1.n * dt
        mdl = self.model
        d_n1 = sum(
            i * (mdl.p[i] * np.cos(i * gam) - mdl.q[i] * np.sin(i * gam))
            for i in range(1, len(mdl.p))
        )
        d_n2 = sum(
            i * (mdl.r[i] * np.cos(i * gam) - mdl.t[i] * np.sin(i * gam))
            for i in range(1, len(mdl.r))
        )
        d_n3 = sum(
            i * (mdl.u[i] * np.cos(i * gam) - mdl.v[i] * np.sin(i * gam))
            for i in range(1, len(mdl.u))
        )
        sg, cg = np.sin(gam), np.cos(gam)
        e1 = (
            ga * d_n1
            - ga * ((-A * sg) * aldd + (A * cg) * bedd + w * (-A + B - C) * (cg * ald + sg * bed))
            - gad * ((-A + B - C) * (sg * ald - cg * bed))
        )
        e2 = (
            ga * d_n2
            - ga * ((-B * cg) * aldd + (-B * sg) * bedd + w * (A - B - C) * (-sg * ald + cg * bed))
            - gad * ((A - B - C) * (cg * ald + sg * bed))
        )
        # note: γ₁ here is periodic (n_γ1 renormalized into ω), α̇₁, β̇₁ include n_α1, n_β1
        harm = 24  # products of the first-order series stay below harmonic 2(m + 1) + m′
        k1, ps, qc = _fourier(e1, harm)
        k2, rs, tc = _fourier(e2, harm)
        rhs = FourierTorque(k1, k2, ps, qc, rs, tc, np.zeros(1), np.zeros(1))
        a2, b2, _ = first_order(A, B, C, w, rhs)
        f = (
            -C * be_star * aldd
            - (C - (A - B) * np.cos(2 * gam)) * ald * bed
            - 0.5 * (A - B) * np.sin(2 * gam) * (ald**2 - bed**2)
            + ga * d_n3
        ) / C
        g = -b1.n * aldd  # × t: the Poisson part, from β₁'s secular term
        f0, fs, fc = _fourier(f, harm)
        _, gs, gc = _fourier(g, harm)
        return a2, b2, (f0, fs, fc, gs, gc)

    def _gamma2(
        self, dt: NDArray, w: float, trig: tuple[NDArray, NDArray]
    ) -> tuple[NDArray, NDArray]:
        f0, fs, fc, gs, gc = self._second[2]  # type: ignore[attr-defined]
        kk = w * np.arange(1, fs.size)
        nk = kk.size

        def particular(tt, sin, cos):
            val = 0.5 * f0 * tt**2 - ((fs[1:] / kk**2) @ sin + (fc[1:] / kk**2) @ cos)
            val += tt * (-((gs[1:] / kk**2) @ sin) - (gc[1:] / kk**2) @ cos)
            val += -((2 * gs[1:] / kk**3) @ cos) + (2 * gc[1:] / kk**3) @ sin
            rate = f0 * tt - ((fs[1:] / kk) @ cos - (fc[1:] / kk) @ sin)
            rate += -((gs[1:] / kk**2) @ sin) - (gc[1:] / kk**2) @ cos
            rate += tt * (-((gs[1:] / kk) @ cos) + (gc[1:] / kk) @ sin)
            rate += (2 * gs[1:] / kk**2) @ sin + (2 * gc[1:] / kk**2) @ cos
            return val, rate

        v, r = particular(dt, trig[0][:nk], trig[1][:nk])
        s0, c0 = _trig(np.array([self.gamma_bar]), nk)
        v0, _ = particular(np.zeros(1), s0, c0)
        return v - v0[0], r

    def angles(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """(α, β, γ) (N, 3) rad and their rates (N, 3) rad/s at epochs (chunks of 65,536)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        angles = np.empty((t.size, 3))
        rates = np.empty((t.size, 3))
        for lo in range(0, t.size, 65_536):
            sl = slice(lo, lo + 65_536)
            angles[sl], rates[sl] = self._angles_chunk(t[sl])
        return angles, rates

    def _weights(self):
        """Rows of sine and cosine weights giving every periodic term at once (cached).

        Row order: α, α̇, β, β̇, γ, γ̇ (first order, then the second-order α₂, α̇₂, β₂, β̇₂), then
        γ₂ and γ̇₂, each as a part without and a part with the factor t. One matrix product per
        table then evaluates them all (the tables are read once).
        """
        cached = self.__dict__.get('_w')
        if cached is not None:
            return cached
        w = self.omega + self.n_gamma1
        series = list(self._first)  # type: ignore[attr-defined]
        if self.order == 2:
            series += list(self._second[:2])  # type: ignore[attr-defined]
            f0, fs, fc, gs, gc = self._second[2]  # type: ignore[attr-defined]
            kmax = max(max(len(x.s) for x in series), len(fs)) - 1
        else:
            kmax = max(len(x.s) for x in series) - 1
        k = np.arange(1, kmax + 1)
        ws, wc, const, secular = [], [], [], []
        sb, cb = np.sin(k * self.gamma_bar), np.cos(k * self.gamma_bar)
        for x in series:
            sk = np.zeros(kmax)
            ck = np.zeros(kmax)
            sk[: len(x.s) - 1], ck[: len(x.c) - 1] = x.s[1:], x.c[1:]
            ws += [sk / (k * w), -ck]
            wc += [ck / (k * w), sk]
            const += [-float((sk * sb + ck * cb) @ (1 / (k * w))), x.n]
            secular += [x.n, 0.0]
        if self.order == 2:
            pad = np.zeros(kmax)

            def v(a):
                out = pad.copy()
                out[: len(a) - 1] = a[1:]
                return out

            fs_, fc_, gs_, gc_ = v(fs), v(fc), v(gs), v(gc)
            kk = k * w
            rows_s = [
                -fs_ / kk**2 + 2 * gc_ / kk**3,
                -gs_ / kk**2,
                fc_ / kk + gs_ / kk**2,
                gc_ / kk,
            ]
            rows_c = [
                -fc_ / kk**2 - 2 * gs_ / kk**3,
                -gc_ / kk**2,
                -fs_ / kk + gc_ / kk**2,
                -gs_ / kk,
            ]
            ws += rows_s
            wc += rows_c
            v0 = float(rows_s[0] @ sb + rows_c[0] @ cb)
            cached = (
                np.array(ws),
                np.array(wc),
                np.array(const),
                np.array(secular),
                kmax,
                w,
                (f0, v0),
            )
        else:
            cached = (np.array(ws), np.array(wc), np.array(const), np.array(secular), kmax, w, None)
        object.__setattr__(self, '_w', cached)
        return cached

    def _angles_chunk(self, t: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
        ws, wc, const, secular, kmax, w, second = self._weights()
        dt = (t - self.t0_ns) * 1e-9
        gam0 = w * dt + self.gamma_bar
        sin, cos = _trig(gam0, kmax)
        out = ws @ sin + wc @ cos  # (rows, N)
        n_series = len(const) // 2
        vals = out[: 2 * n_series] + const[:, None] + secular[:, None] * dt
        # sum the orders of each angle
        al, ald, be, bed, ga, gad = vals[:6]
        if self.order == 2:
            f0, v0 = second
            al, ald, be, bed = al + vals[6], ald + vals[7], be + vals[8], bed + vals[9]
            g2 = 0.5 * f0 * dt**2 + out[10] + dt * out[11] - v0
            g2d = f0 * dt + out[12] + dt * out[13]
            ga, gad = ga + g2, gad + g2d
        return np.column_stack([al, be, gam0 + ga]), np.column_stack([ald, bed, w + gad])

    def body_rate(self, angles: NDArray, rates: NDArray) -> NDArray[np.float64]:
        """(p, q, r) from the 1-2-3 angles and their rates (Bois eq. 1)."""
        _, b, g = angles.T
        ad, bd, gd = rates.T
        return np.column_stack(
            [
                ad * np.cos(b) * np.cos(g) + bd * np.sin(g),
                -ad * np.cos(b) * np.sin(g) + bd * np.cos(g),
                ad * np.sin(b) + gd,
            ]
        )

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """``body_from_gcrf`` and the body rate at epochs."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        ang, rates = self.angles(t)
        # scipy's from_euler costs ~3 µs/epoch; the compiled product of the three elementary
        # quaternions, with Bois's eq. (1) for the rate (``body_rate``), one pass.
        q, w = euler_123_attitude(np.ascontiguousarray(ang), np.ascontiguousarray(rates))
        if not np.allclose(self.gcrf_from_oxyz.as_matrix(), np.eye(3)):
            q = compose_xyzw(q, np.broadcast_to(self.gcrf_from_oxyz.inv().as_quat(), q.shape))
        return AttitudeState(t, make_continuous_nan(q), w)

    def with_model(self, model: FourierTorque) -> BoisTheory:
        """The same theory with another torque model."""
        return replace(self, model=model)


def integrate_euler_state(
    A: float,
    B: float,
    C: float,
    model: FourierTorque,
    angles0: ArrayLike,
    rates0: ArrayLike,
    t_s: ArrayLike,
    rtol: float = 1e-13,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Numerical reference: Euler's equations (8) with kinematics (2), torques at the true γ.

    Returns the 1-2-3 angles (N, 3) rad and the body's angular velocity (p, q, r) (N, 3) rad/s
    in body axes at times t_s (s from the initial state), DOP853.
    """
    a0, b0, g0 = np.asarray(angles0, float)
    ad, bd, gd = np.asarray(rates0, float)
    p0 = ad * np.cos(b0) * np.cos(g0) + bd * np.sin(g0)
    q0 = -ad * np.cos(b0) * np.sin(g0) + bd * np.cos(g0)
    r0 = ad * np.sin(b0) + gd

    def rhs(_, y):
        _al, be, ga, p, q, r = y
        n1, n2, n3 = model.torque(ga)[0]
        k = p * np.cos(ga) - q * np.sin(ga)
        return [
            k / np.cos(be),
            p * np.sin(ga) + q * np.cos(ga),
            r - k * np.tan(be),
            (n1 - (C - B) * q * r) / A,
            (n2 - (A - C) * p * r) / B,
            (n3 - (B - A) * p * q) / C,
        ]

    t = np.asarray(t_s, dtype=np.float64)
    sol = solve_ivp(
        rhs,
        (0.0, float(t[-1])),
        [a0, b0, g0, p0, q0, r0],
        method='DOP853',
        rtol=rtol,
        atol=1e-15,
        t_eval=t,
    )
    if not sol.success:
        msg = f'Euler equations: integration failed ({sol.message})'
        raise RuntimeError(msg)
    return sol.y[:3].T, sol.y[3:].T


def fit_to_angles(
    theory: BoisTheory,
    t_ns: ArrayLike,
    angles: ArrayLike,
    *,
    fit: tuple[str, ...] = ('n_gamma1', 'gamma_bar', 'offsets'),
) -> tuple[BoisTheory, NDArray[np.float64], dict]:
    """Fit n_γ1, γ̄₀ and the initial offsets and drifts of α, β to observed 1-2-3 angles.

    The observed angles minus the theory's are minimized in least squares over the interval.
    Returns (the fitted theory, residuals (N, 3) rad, the fitted parameters).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    obs = np.asarray(angles, dtype=np.float64)
    dt = (t - theory.t0_ns) * 1e-9

    def model(x):
        th = replace(theory, n_gamma1=x[0], gamma_bar=x[1])
        ang, _ = th.angles(t)
        ang[:, 0] += x[2] + x[4] * dt
        ang[:, 1] += x[3] + x[5] * dt
        return ang

    def resid(x):
        d = model(x) - obs
        d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return d.ravel()

    x0 = np.array([theory.n_gamma1, theory.gamma_bar, 0, 0, 0, 0], dtype=np.float64)
    free = np.array(['n_gamma1' in fit, 'gamma_bar' in fit] + ['offsets' in fit] * 4)
    scale = np.array([1e-7, 1e-6, 1e-6, 1e-6, 1e-9, 1e-9])

    def wrapped(y):
        x = x0.copy()
        x[free] = y * scale[free]
        return resid(x)

    sol = least_squares(wrapped, np.zeros(int(free.sum())), method='lm', xtol=1e-15, ftol=1e-15)
    x = x0.copy()
    x[free] = sol.x * scale[free]
    fitted = replace(theory, n_gamma1=x[0], gamma_bar=x[1])
    params = {
        'n_gamma1': x[0],
        'gamma_bar': x[1],
        'alpha_offset': x[2],
        'beta_offset': x[3],
        'alpha_drift': x[4],
        'beta_drift': x[5],
    }
    return fitted, resid(x).reshape(-1, 3), params


__all__ = [
    'HIPPARCOS_C',
    'HIPPARCOS_OMEGA',
    'HIPPARCOS_TORQUE',
    'BoisTheory',
    'FourierTorque',
    'Series',
    'first_order',
    'fit_to_angles',
    'integrate_euler_state',
]
