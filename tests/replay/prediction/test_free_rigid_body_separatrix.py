"""The free rigid body near its unstable axis, on it, and in pure spins.

The reference is the same closed form (Bois, appendix III) evaluated at 40 digits with
mpmath's own Jacobi functions and elliptic integrals, from the same double-precision inputs;
it shares no code with ``replay.prediction.free_rigid_body`` or ``jacobi_elliptic``. Its
formulas are the integrator's: DOP853 agrees with it to 1e-9 away from the separatrix. Near
the separatrix the integrator cannot serve as a reference over ten periods: each passage by
the unstable axis multiplies its local error by about 1/√(1 − k²) (measured: 5e-12 rad at
1 − k² = 1e-2, 2e-10 at 1e-4, 6e-8 at 1e-6, 2e-3 at 1e-11), so it is checked where that
growth leaves it a 1e-9 reference.

Budget for the closed form (ε = 1.1e-16, m₁ = 1 − k²): every constant comes from m₁ formed
without cancellation, the argument is reduced by the period (its rounding grows as ε × λt,
λt ≤ 40 K ≤ 700 rad over ten periods), and ψ's elliptic integral is taken from sn and cn
rather than from am u. What remains is the AGM's first backward step, arcsin(x) with
1 − x ≈ 2√m₁ at the fold point w = K/2: the amplitude there carries ≈ ε/m₁^¼, which the
rates see once (≈ ε/m₁^¼) and ψ's integral again through dΠ/dφ ≈ 1/m₁^¼ (≈ ε/√m₁). Bounds:
attitude max(1e-11, ε/√m₁) (1.1e-9 at m₁ = 1e-14), rate max(1e-12, 10 ε/m₁^¼), inside the
issue's 1e-8 rad and 1e-9 rad/s everywhere in the range.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_dynamics import RigidBody
from replay.prediction.free_rigid_body import FreeRigidBody
from replay.prediction.jacobi_elliptic import elliptic_f, jacobi, quarter_period

Q0 = Rotation.from_euler('xyz', [0.3, -0.2, 1.0])
M1_VALUES = [1e-2, 1e-4, 1e-6, 1e-8, 1.2e-11, 1e-14]


def _momentum_frame(body_from_gcrf0: Rotation, l_body: np.ndarray) -> Rotation:
    l_gcrf = body_from_gcrf0.inv().apply(l_body)
    z = l_gcrf / np.linalg.norm(l_gcrf)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z]))


def mpmath_solution(moments, omega0, body_from_gcrf0, t_s):
    """``body_from_gcrf`` and the body rate at 40 digits, for axes already ordered (A, B, C).

    C is the spin axis (the largest moment for L² > 2TB, the smallest otherwise) and B the
    intermediate one, so no relabelling is needed.
    """
    with mp.workdps(40):
        a, b, c = (mp.mpf(x) for x in moments)
        p0, q0, r0 = (mp.mpf(x) for x in omega0)
        two_t = a * p0**2 + b * q0**2 + c * r0**2
        l2 = a**2 * p0**2 + b**2 * q0**2 + c**2 * r0**2
        big_r = mp.sqrt((l2 - two_t * a) / (c * (c - a))) * mp.sign(r0)
        big_p = mp.sqrt((two_t * c - l2) / (a * (c - a))) * mp.sign((c - b) * big_r)
        big_q = mp.sqrt((two_t * c - l2) / (b * (c - b)))
        lam = mp.sqrt((c - b) * (l2 - two_t * a) / (a * b * c))
        m = (a - b) * (l2 - two_t * c) / ((c - b) * (l2 - two_t * a))
        n = 1 - b * (c - a) / (a * (c - b))
        big_l, big_k = mp.sqrt(l2), mp.ellipk(m)
        u0 = mp.re(mp.ellipf(mp.atan2(q0 / big_q, p0 / big_p), m))

        def amplitude(u):
            base = mp.atan2(mp.re(mp.ellipfun('sn', u, m=m)), mp.re(mp.ellipfun('cn', u, m=m)))
            if mp.isinf(big_k):
                return base
            return base + 2 * mp.pi * mp.nint((mp.pi * u / (2 * big_k) - base) / (2 * mp.pi))

        gcrf_from_l = _momentum_frame(body_from_gcrf0, np.asarray(moments) * omega0)
        l_from_body0 = (body_from_gcrf0 * gcrf_from_l).inv()
        phi0 = float(mp.atan2(a * p0, b * q0))
        first = (l_from_body0 * Rotation.from_rotvec([0, 0, -phi0])).as_matrix()[:, 0]
        psi0 = mp.atan2(first[1], first[0])
        pi0 = mp.re(mp.ellippi(n, amplitude(u0), m))
        angles, rates = [], []
        for t in t_s:
            u = u0 + lam * mp.mpf(float(t))
            sn, cn, dn = (mp.re(mp.ellipfun(f, u, m=m)) for f in ('sn', 'cn', 'dn'))
            p, q, r = big_p * cn, big_q * sn, big_r * dn
            psi = psi0 + big_l * mp.mpf(float(t)) / c
            psi += big_l * (c - a) / (c * a * lam) * (mp.re(mp.ellippi(n, amplitude(u), m)) - pi0)
            theta = mp.atan2(mp.sqrt((a * p) ** 2 + (b * q) ** 2), c * r)
            angles.append(
                [float(mp.fmod(psi, 2 * mp.pi)), float(theta), float(mp.atan2(a * p, b * q))]
            )
            rates.append([float(p), float(q), float(r)])
    l_from_body = Rotation.from_euler('ZXZ', np.array(angles))
    return l_from_body.inv() * gcrf_from_l.inv(), np.array(rates)


def near_separatrix(moments, m1):
    """An initial rate with 1 − k² ≈ m1: close to the intermediate axis (B = 3)."""
    if moments == (2.0, 3.0, 4.0):  # L² > 2TB: turns about C = 4; 1 − k² = 4ε²/3
        eps = np.sqrt(0.75 * m1)
        return np.array([eps, 1.0, eps])
    eps = np.sqrt(0.375 * m1)  # (4, 3, 2), L² < 2TB: turns about C = 2; 1 − k² ≈ 8ε²/3
    return np.array([eps, 1.0, 2 * eps])


def _epochs(period_s: float, count: int = 161) -> np.ndarray:
    return np.round(np.linspace(0.0, 10 * period_s, count) * 1e9).astype(np.int64)


@pytest.mark.parametrize('moments', [(2.0, 3.0, 4.0), (4.0, 3.0, 2.0)])
@pytest.mark.parametrize('m1', M1_VALUES)
def test_closed_form_matches_40_digits_over_ten_periods(moments, m1, capsys):
    w0 = near_separatrix(moments, m1)
    body = FreeRigidBody(moments, 0, Q0, tuple(w0))
    t = _epochs(body.nutation_period_s)
    state = body.attitude(t)
    ref_q, ref_w = mpmath_solution(moments, w0, Q0, t * 1e-9)
    err_att = np.max((state.body_from_gcrf * ref_q.inv()).magnitude())
    err_rate = np.max(np.abs(state.omega_body - ref_w))
    with capsys.disabled():
        print(
            f'\nfree rigid body {moments}, 1 − k² = {m1:.1e}: attitude {err_att:.1e} rad, rate {err_rate:.1e} rad/s against 40 digits'
        )
    assert np.all(np.isfinite(state.body_from_gcrf_xyzw)) and np.all(np.isfinite(state.omega_body))
    assert err_att <= max(1e-11, 1.1e-16 / np.sqrt(m1)) and err_att <= 1e-8
    assert err_rate <= max(1e-12, 1.1e-15 / m1**0.25) and err_rate <= 1e-9
    inertia = np.asarray(moments)
    energy = np.sum(inertia * state.omega_body**2, axis=1)
    momentum = state.body_from_gcrf.inv().apply(inertia * state.omega_body)
    assert np.ptp(energy) / energy[0] < 1e-12
    assert (
        np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]) < 1e-12
    )
    assert np.array_equal(body.omega_body(t), state.omega_body)


@pytest.mark.parametrize('m1', [1e-2, 1e-4])
def test_closed_form_matches_dop853_where_the_integrator_holds(m1):
    w0 = near_separatrix((2.0, 3.0, 4.0), m1)
    body = FreeRigidBody((2.0, 3.0, 4.0), 0, Q0, tuple(w0))
    t = _epochs(body.nutation_period_s, 401)
    closed = body.attitude(t)
    numeric = RigidBody(np.diag([2.0, 3.0, 4.0])).propagate(
        0, Q0.as_quat(), w0, t, rtol=1e-13, atol=1e-15
    )
    assert np.max((closed.body_from_gcrf * numeric.body_from_gcrf.inv()).magnitude()) < 1e-9
    assert np.max(np.abs(closed.omega_body - numeric.omega_body)) < 1e-9


def test_the_issue_cases_stay_bounded():
    # 1 − k² = 1.2e-11: scipy's ellipj gave |ω| = 4.3e66 within three periods; the largest
    # |ω| on this orbit is √(P² + R²) = √(3/4 + 3/8) + O(ε²) (at q = 0), 1.0607
    body = FreeRigidBody((2.0, 3.0, 4.0), 0, Rotation.identity(), (3e-6, 1.0, 3e-6))
    t = np.round(np.linspace(0, 3 * body.nutation_period_s, 3001) * 1e9).astype(np.int64)
    assert np.max(np.linalg.norm(body.omega_body(t), axis=1)) <= np.sqrt(1.125) + 1e-9
    # (1e-6, 1, 1e-6): "Found zero norm quaternions" from t ≈ 970 s
    body = FreeRigidBody((2.0, 3.0, 4.0), 0, Rotation.identity(), (1e-6, 1.0, 1e-6))
    state = body.attitude(np.arange(0, 2000, 5) * 10**9)
    assert np.allclose(np.linalg.norm(state.body_from_gcrf_xyzw, axis=1), 1.0)


def test_on_the_separatrix_itself():
    # A = 2, B = 3, C = 6 and ω = (3ε, 1, ε) with ε a power of two: L² − 2TB = 0 exactly
    eps = 2.0**-10
    w0 = np.array([3 * eps, 1.0, eps])
    body = FreeRigidBody((2.0, 3.0, 6.0), 0, Q0, tuple(w0))
    assert body.nutation_period_s == np.inf
    t = np.round(np.linspace(0, 60.0, 121) * 1e9).astype(np.int64)
    state = body.attitude(t)
    ref_q, ref_w = mpmath_solution((2.0, 3.0, 6.0), w0, Q0, t * 1e-9)
    assert np.max((state.body_from_gcrf * ref_q.inv()).magnitude()) < 1e-9
    assert np.max(np.abs(state.omega_body - ref_w)) < 1e-12
    # the motion tends to the unstable axis: p and r decay as sech, ω → (0, ±Q, 0)
    assert np.linalg.norm(state.omega_body[-1, [0, 2]]) < 1e-3 * np.linalg.norm(w0[[0, 2]])


@pytest.mark.parametrize(
    'w0', [(0.0, 0.0, 0.7), (0.0, -0.4, 0.0), (1.3, 0.0, 0.0), (0.0, 0.0, 0.0)]
)
def test_pure_spins_are_uniform_rotations(w0):
    body = FreeRigidBody((2.0, 3.0, 4.0), 0, Q0, w0)
    t = np.round(np.linspace(0, 100.0, 201) * 1e9).astype(np.int64)
    state = body.attitude(t)
    # gcrf_from_body(t) = gcrf_from_body0 · exp(ω t): scipy alone, no closed form involved
    expected = (Q0.inv() * Rotation.from_rotvec(np.outer(t * 1e-9, w0))).inv()
    assert np.max((state.body_from_gcrf * expected.inv()).magnitude()) < 1e-12
    assert np.array_equal(state.omega_body, np.tile(w0, (t.size, 1)))
    numeric = RigidBody(np.diag([2.0, 3.0, 4.0])).propagate(
        0, Q0.as_quat(), w0, t, rtol=1e-13, atol=1e-15
    )
    assert np.max((state.body_from_gcrf * numeric.body_from_gcrf.inv()).magnitude()) < 1e-9


def test_jacobi_functions_against_40_digits_as_m_tends_to_one():
    for m1 in (1e-2, 1e-8, 1e-14, 1e-20, 0.0):
        big_k = quarter_period(m1)
        span = 40.0 if np.isinf(big_k) else 40 * big_k
        u = np.concatenate([np.linspace(-span, span, 201), [0.0]])
        if np.isfinite(big_k):
            u = np.concatenate([u, [big_k, 2 * big_k, 3 * big_k - 1e-9]])
        sn, cn, dn, am = jacobi(u, m1)
        with mp.workdps(40):
            m = 1 - mp.mpf(m1)
            for i, x in enumerate(u):
                ref = [float(mp.re(mp.ellipfun(f, mp.mpf(x), m=m))) for f in ('sn', 'cn', 'dn')]
                # the reduction's rounding grows with |u|; the AGM's first arcsin adds ε/m₁^¼
                bound = 4e-15 * (abs(x) + 10) + (1.1e-15 / m1**0.25 if m1 else 0.0)
                assert abs(sn[i] - ref[0]) < bound and abs(cn[i] - ref[1]) < bound
                assert abs(dn[i] - ref[2]) < bound
        assert np.allclose(np.sin(am), sn, atol=1e-12) and np.allclose(np.cos(am), cn, atol=1e-12)
        assert np.all(np.diff(am[:201]) >= 0)  # continuous, non-decreasing (saturates at m₁ = 0)


def test_incomplete_integral_of_the_first_kind_inverts_the_amplitude():
    for m1 in (0.5, 1e-6, 1e-14):
        u = np.linspace(-5 * quarter_period(m1), 5 * quarter_period(m1), 101)
        _, _, _, am = jacobi(u, m1)
        with mp.workdps(40):
            ref = np.array([float(mp.ellipf(mp.mpf(float(a)), 1 - mp.mpf(m1))) for a in am])
        assert np.max(np.abs(elliptic_f(am, m1) - ref)) < 1e-12 * quarter_period(m1)
