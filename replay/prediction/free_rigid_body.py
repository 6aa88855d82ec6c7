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
integral of the third kind evaluated with Carlson's R_F and R_J (scipy.special). The 3-1-3
angles are singular when the body turns exactly about L (no nutation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation
from scipy.special import ellipj, ellipk, ellipkinc, elliprf, elliprj

from replay.prediction.attitude_provider import AttitudeState, make_continuous_nan


def elliptic_pi(n: float, phi: NDArray[np.float64], m: float) -> NDArray[np.float64]:
    """Π(n; φ, m) = ∫₀^φ dθ / ((1 − n sin²θ) √(1 − m sin²θ)), any real φ (n < 1, 0 ≤ m < 1)."""
    phi = np.asarray(phi, dtype=np.float64)
    turns = np.round(phi / np.pi)
    r = phi - turns * np.pi  # in [−π/2, π/2]
    s, c = np.sin(r), np.cos(r)
    part = s * elliprf(c * c, 1 - m * s * s, 1.0) + n / 3 * s**3 * elliprj(
        c * c, 1 - m * s * s, 1.0, 1 - n * s * s
    )
    complete = elliprf(0.0, 1 - m, 1.0) + n / 3 * elliprj(0.0, 1 - m, 1.0, 1 - n)
    return part + 2 * turns * complete


def _elliptic_f(phi: float, m: float) -> float:
    """F(φ, m) for any real φ (quarter-period reduction)."""
    turns = np.round(phi / np.pi)
    return float(ellipkinc(phi - turns * np.pi, m) + 2 * turns * ellipk(m))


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
        if len(set(inertia.tolist())) < 3:
            msg = 'free rigid body: expected three distinct principal moments (an axisymmetric body has a simpler solution)'
            raise ValueError(msg)
        two_t = float(inertia @ w**2)
        l2 = float(np.sum((inertia * w) ** 2))
        order = np.argsort(inertia)
        mid = order[1]
        spin_axis = order[2] if l2 > two_t * inertia[mid] else order[0]
        other = order[0] if spin_axis == order[2] else order[2]
        perm = np.zeros((3, 3))
        perm[0, other], perm[1, mid], perm[2, spin_axis] = 1.0, 1.0, 1.0
        if np.linalg.det(perm) < 0:
            perm[0] *= -1  # a proper rotation: flip the first relabelled axis
        object.__setattr__(self, '_perm', perm)  # primed_from_body
        a, b, c = inertia[other], inertia[mid], inertia[spin_axis]
        p0, q0, r0 = perm @ w
        big_p = np.sqrt((two_t * c - l2) / (a * (c - a)))
        big_q = np.sqrt((two_t * c - l2) / (b * (c - b)))
        big_r = np.sqrt((l2 - two_t * a) / (c * (c - a))) * np.sign(r0)
        big_p *= np.sign((c - b) * big_r)
        lam = np.sqrt((c - b) * (l2 - two_t * a) / (a * b * c))
        m = (a - b) * (l2 - two_t * c) / ((c - b) * (l2 - two_t * a))
        phi0 = np.arctan2(q0 / big_q, p0 / big_p)
        u0 = _elliptic_f(float(phi0), float(m))
        big_l = np.sqrt(l2)
        # The momentum frame: Z along L (fixed in GCRF), X any fixed perpendicular.
        l_gcrf = self.body_from_gcrf0.inv().apply(inertia * w)
        z = l_gcrf / big_l
        ref = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
        x = ref - z * (ref @ z)
        x /= np.linalg.norm(x)
        gcrf_from_l = Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z]))
        primed_from_l = Rotation.from_matrix(perm) * self.body_from_gcrf0 * gcrf_from_l
        psi0 = primed_from_l.inv().as_euler('ZXZ')[0]
        n = 1 - b * (c - a) / (a * (c - b))
        object.__setattr__(
            self,
            '_c',
            {
                'A': a,
                'B': b,
                'C': c,
                'P': big_p,
                'Q': big_q,
                'R': big_r,
                'lam': lam,
                'm': m,
                'u0': u0,
                'L': big_l,
                'n': n,
                'psi0': psi0,
                'gcrf_from_l': gcrf_from_l,
                'two_t': two_t,
            },
        )

    @property
    def nutation_period_s(self) -> float:
        """Period of ω in the body, 4K(k)/λ, s."""
        c = self._c  # type: ignore[attr-defined]
        return float(4 * ellipk(c['m']) / c['lam'])

    def omega_body(self, t_ns: ArrayLike) -> NDArray[np.float64]:
        """Body rate at epochs, rad/s (N, 3)."""
        c = self._c  # type: ignore[attr-defined]
        u = c['u0'] + c['lam'] * (np.asarray(t_ns, dtype=np.int64) - self.t0_ns) * 1e-9
        sn, cn, dn, _ = ellipj(u, c['m'])
        primed = np.column_stack([c['P'] * cn, c['Q'] * sn, c['R'] * dn])
        return primed @ self._perm  # type: ignore[attr-defined]  # body = permᵀ primed

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:
        """Attitude ``body_from_gcrf`` and body rate at epochs."""
        c = self._c  # type: ignore[attr-defined]
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        dt = (t - self.t0_ns) * 1e-9
        u = c['u0'] + c['lam'] * dt
        sn, cn, dn, am = ellipj(u, c['m'])
        p, q, r = c['P'] * cn, c['Q'] * sn, c['R'] * dn
        theta = np.arccos(np.clip(c['C'] * r / c['L'], -1.0, 1.0))
        phi = np.arctan2(c['A'] * p, c['B'] * q)
        _, _, _, am0 = ellipj(c['u0'], c['m'])
        psi = (
            c['psi0']
            + c['L'] * dt / c['C']
            + c['L']
            * (c['C'] - c['A'])
            / (c['C'] * c['A'] * c['lam'])
            * (elliptic_pi(c['n'], am, c['m']) - elliptic_pi(c['n'], np.array(am0), c['m']))
        )
        l_from_primed = Rotation.from_euler('ZXZ', np.column_stack([psi, theta, phi]))
        body_from_gcrf = (
            Rotation.from_matrix(self._perm.T) * l_from_primed.inv() * c['gcrf_from_l'].inv()
        )  # type: ignore[attr-defined]
        primed = np.column_stack([p, q, r])
        return AttitudeState(t, make_continuous_nan(body_from_gcrf.as_quat()), primed @ self._perm)  # type: ignore[attr-defined]


__all__ = ['FreeRigidBody', 'elliptic_pi']
