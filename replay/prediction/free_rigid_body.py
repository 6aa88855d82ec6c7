"""The torque-free rigid body in closed form (Jacobi elliptic functions; Bois, appendix III).

With principal moments A, B, C (the body turning about C: C the largest with L² > 2TB, or the
smallest with L² < 2TB; the axes are relabelled by a proper rotation to put any body in that
form), energy 2T = Ap² + Bq² + Cr² and momentum L² = A²p² + B²q² + C²r²:

    p = P cn u,  q = Q sn u,  r = R dn u,   u = u₀ + λ (t − t₀),
    P² = (2TC − L²)/(A(C − A)),  Q² = (2TC − L²)/(B(C − B)),  R² = (L² − 2TA)/(C(C − A)),
    λ² = (C − B)(L² − 2TA)/(ABC),  k² = (A − B)(L² − 2TC)/((C − B)(L² − 2TA))  (0 < k² < 1:
    the notes' erratum of the printed "> 1").

The signs follow Euler's equations (Q > 0, R of the sign of r, P of the sign of (C − B) R).
The attitude, in a frame whose Z is the fixed angular momentum, is the 3-1-3 sequence
(ψ, θ, φ): cos θ = C r/L, tan φ = A p/(B q), and ψ = ψ₀ + L t/C + L(C − A)/(C A λ) ·
[Π(n; am u, k) − Π(n; am u₀, k)], n = 1 − B(C − A)/(A(C − B)), the incomplete elliptic
integral of the third kind evaluated with Carlson's R_F and R_J (scipy.special) from sn u and
cn u (not from am u, whose rounding near u = K the integral would amplify by 1/dn).

Near the separatrix (L² → 2TB, the body close to its unstable intermediate axis) k² → 1 and
every quantity is taken from the complementary parameter 1 − k² = (C − A)(L² − 2TB) /
((C − B)(L² − 2TA)) formed without cancellation: 2TC − L², L² − 2TA and L² − 2TB are sums
Σ Iᵢ(Iᵢ − X) ωᵢ² of the initial rate's components, and the Jacobi functions come from
``replay.prediction.jacobi_elliptic`` (argument reduction by the quarter period, the AGM,
the quarter-period fold near K), which stays accurate to 1 − k² = 0 (the separatrix itself,
in hyperbolic functions). A rate along a principal axis (a pure spin, about any of the three)
is a uniform rotation. θ is taken by atan2 and ψ₀ from the momentum frame directly, so a
body turning almost exactly about L (θ → 0, where 3-1-3 angles are singular) keeps its digits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from replay.prediction import jacobi_elliptic as je
from replay.prediction.attitude_provider import AttitudeState, make_continuous_nan


def elliptic_pi(
    n: float, phi: NDArray[np.float64], m: float, *, m1: float | None = None
) -> NDArray[np.float64]:
    """Π(n; φ, m) = ∫₀^φ dθ / ((1 − n sin²θ) √(1 − m sin²θ)), any real φ (n < 1, 0 ≤ m ≤ 1).

    ``m1`` = 1 − m, when known more precisely than ``1 - m`` (near m = 1).
    """
    return je.elliptic_pi(n, phi, 1.0 - m if m1 is None else m1)


def _momentum_gaps(inertia: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """L² − 2T·Iⱼ for each principal moment Iⱼ, as Σᵢ Iᵢ(Iᵢ − Iⱼ)ωᵢ² (no cancellation)."""
    return np.array([np.sum(inertia * (inertia - ij) * w**2) for ij in inertia])


def _relabelling(inertia: NDArray[np.float64], gaps: NDArray[np.float64]) -> NDArray[np.float64]:
    """``primed_from_body``: a proper axis relabelling that puts the spin axis third."""
    order = np.argsort(inertia)
    mid = order[1]
    # L² − 2TB > 0: the body turns about the largest moment; < 0: about the smallest
    spin_axis = order[2] if gaps[mid] >= 0 else order[0]
    other = order[0] if spin_axis == order[2] else order[2]
    perm = np.zeros((3, 3))
    perm[0, other], perm[1, mid], perm[2, spin_axis] = 1.0, 1.0, 1.0
    if np.linalg.det(perm) < 0:
        perm[0] *= -1  # a proper rotation: flip the first relabelled axis
    return perm


def _momentum_frame(body_from_gcrf0: Rotation, l_body: NDArray[np.float64]) -> Rotation:
    """``gcrf_from_l``: Z along the (fixed) angular momentum, X any fixed perpendicular."""
    l_gcrf = body_from_gcrf0.inv().apply(l_body)
    z = l_gcrf / np.linalg.norm(l_gcrf)
    ref = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = ref - z * (ref @ z)
    x /= np.linalg.norm(x)
    return Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z]))


@dataclass(frozen=True)
class FreeRigidBody:
    """A torque-free rigid body from its state at t₀.

    Attributes:
        principal_moments: (I₁, I₂, I₃) kg·m² about the body axes (principal axes).
        t0_ns: Epoch of the initial state, UTC int64 ns.
        body_from_gcrf0: Initial attitude.
        omega0_body: Initial body rate, rad/s.
    """

    principal_moments: tuple[float, float, float]
    t0_ns: int
    body_from_gcrf0: Rotation
    omega0_body: tuple[float, float, float]

    def __post_init__(self) -> None:
        inertia = np.asarray(self.principal_moments, float)
        w = np.asarray(self.omega0_body, float)
        if not (np.all(np.isfinite(inertia)) and np.all(inertia > 0) and np.all(np.isfinite(w))):
            msg = f'free rigid body: expected positive finite moments and a finite rate, found {inertia.tolist()} kg·m², {w.tolist()} rad/s'
            raise ValueError(msg)
        if len(set(inertia.tolist())) < 3:
            msg = 'free rigid body: expected three distinct principal moments (an axisymmetric body has a simpler solution)'
            raise ValueError(msg)
        object.__setattr__(self, '_c', self._constants(inertia, w))

    def _constants(self, inertia: NDArray[np.float64], w: NDArray[np.float64]) -> dict:
        """The solution's constants, or ``{'spin': True}`` for a uniform rotation."""
        if np.count_nonzero(w) <= 1:
            return {'spin': True}
        gaps = _momentum_gaps(inertia, w)
        perm = _relabelling(inertia, gaps)
        a, b, c = np.abs(perm) @ inertia
        g_a, g_b, g_c = np.abs(perm) @ gaps  # L² − 2TA, L² − 2TB, L² − 2TC
        p0, q0, r0 = perm @ w
        big_p = np.sqrt(-g_c / (a * (c - a)))
        big_q = np.sqrt(-g_c / (b * (c - b)))
        big_r = np.sqrt(g_a / (c * (c - a))) * np.sign(r0)
        big_p *= np.sign((c - b) * big_r)
        lam = np.sqrt((c - b) * g_a / (a * b * c))
        m1 = float(min(max((c - a) * g_b / ((c - b) * g_a), 0.0), 1.0))
        u0 = float(je.argument(q0 / big_q, p0 / big_p, m1))
        if not np.isfinite(u0):  # at the unstable axis itself: it stays there
            return {'spin': True}
        big_l = float(np.linalg.norm(inertia * w))
        gcrf_from_l = _momentum_frame(self.body_from_gcrf0, inertia * w)
        primed_from_l = Rotation.from_matrix(perm) * self.body_from_gcrf0 * gcrf_from_l
        # ψ₀ from l_from_primed·Rz(−φ₀) = Rz(ψ₀)·Rx(θ₀): its first column is (cos ψ₀, sin ψ₀, 0)
        phi0 = np.arctan2(a * p0, b * q0)
        first = (primed_from_l.inv() * Rotation.from_rotvec([0, 0, -phi0])).as_matrix()[:, 0]
        return {
            'spin': False, 'A': a, 'B': b, 'C': c, 'P': big_p, 'Q': big_q, 'R': big_r,
            'lam': lam, 'm1': m1, 'u0': u0, 'L': big_l, 'n': 1 - b * (c - a) / (a * (c - b)),
            'psi0': float(np.arctan2(first[1], first[0])),
            'gcrf_from_l': gcrf_from_l, 'perm': perm,
        }  # fmt: skip

    @property
    def nutation_period_s(self) -> float:
        """Period of ω in the body, 4K(k)/λ, s (infinite for a pure spin or on the separatrix)."""
        c = self._c  # type: ignore[attr-defined]
        if c['spin']:
            return float(np.inf)
        return float(4 * je.quarter_period(c['m1']) / c['lam'])

    def _elapsed(self, t_ns: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        return t, (t - self.t0_ns) * 1e-9

    def _primed_rates(self, dt: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        c = self._c  # type: ignore[attr-defined]
        sn, cn, dn, _ = je.jacobi(c['u0'] + c['lam'] * dt, c['m1'])
        return c['P'] * cn, c['Q'] * sn, c['R'] * dn

    def omega_body(self, t_ns: ArrayLike) -> NDArray[np.float64]:
        """Body rate at epochs, rad/s (N, 3)."""
        c = self._c  # type: ignore[attr-defined]
        t, dt = self._elapsed(t_ns)
        if c['spin']:
            return np.tile(np.asarray(self.omega0_body, float), (t.size, 1))
        p, q, r = self._primed_rates(dt)
        return np.column_stack([p, q, r]) @ c['perm']  # body = permᵀ primed

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """Attitude ``body_from_gcrf`` and body rate at epochs."""
        c = self._c  # type: ignore[attr-defined]
        t, dt = self._elapsed(t_ns)
        if c['spin']:
            w = np.asarray(self.omega0_body, float)
            q = (Rotation.from_rotvec(-np.outer(dt, w)) * self.body_from_gcrf0).as_quat()
            return AttitudeState(t, make_continuous_nan(q), np.tile(w, (t.size, 1)))
        p, q, r = self._primed_rates(dt)
        theta = np.arctan2(np.hypot(c['A'] * p, c['B'] * q), c['C'] * r)
        phi = np.arctan2(c['A'] * p, c['B'] * q)
        scale = c['L'] * (c['C'] - c['A']) / (c['C'] * c['A'] * c['lam'])
        pi_u = je.elliptic_pi_of_argument(c['n'], c['u0'] + c['lam'] * dt, c['m1'])
        pi_0 = je.elliptic_pi_of_argument(c['n'], c['u0'], c['m1'])
        psi = c['psi0'] + c['L'] * dt / c['C'] + scale * (pi_u - pi_0)
        l_from_primed = Rotation.from_euler('ZXZ', np.column_stack([psi, theta, phi]))
        body_from_gcrf = (
            Rotation.from_matrix(c['perm'].T) * l_from_primed.inv() * c['gcrf_from_l'].inv()
        )
        rates = np.column_stack([p, q, r]) @ c['perm']
        return AttitudeState(t, make_continuous_nan(body_from_gcrf.as_quat()), rates)


__all__ = ['FreeRigidBody', 'elliptic_pi']
