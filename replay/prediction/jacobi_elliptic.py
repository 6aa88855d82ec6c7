"""Jacobi elliptic functions and incomplete integrals that stay accurate as the parameter m → 1.

Every function takes the complementary parameter m₁ = 1 − m, not m: near the separatrix of a
free rigid body m₁ is 1e-10 or smaller, and ``1 − m`` formed from a rounded m would keep
only a few of its digits. Where ``scipy.special.ellipj`` switches below m₁ ≈ 1e-9 to a
first-order expansion valid only for small u (and does not reduce u by the period), these
functions:

- reduce u by the half period 2K (K from ``scipy.special.ellipkm1(m₁)``, exact in m₁) to
  w ∈ [−K, K], then fold |w| > K/2 onto K − |w| with the quarter-period identities
  sn(K − v) = cn v / dn v, cn(K − v) = k′ sn v / dn v, dn(K − v) = k′ / dn v (k′ = √m₁);
- evaluate the reduced argument by the arithmetic-geometric mean (descending Landen;
  Abramowitz and Stegun 16.4) started from b₀ = √m₁, and dn as √(cn² + m₁ sn²), which has
  no cancellation;
- on the separatrix itself (m₁ = 0) use the closed forms tanh, sech and the Gudermannian.

The inverse (the argument u of given sn and cn) and Legendre's incomplete integrals F and Π
use Carlson's R_F and R_J (``scipy.special``) with 1 − m sin²φ written cos²φ + m₁ sin²φ, and
the same quarter-period fold, so that an argument near K (the body near its unstable axis,
where dF/dφ = 1/dn ≈ 1/√m₁) is found from its complement, K − v, without losing digits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ellipkm1, elliprf, elliprj

_MAX_AGM_STEPS = 64

# π as a sum of two doubles (fdlibm's 2·pio2_1 and 2·pio2_1t): _PI_HI has 33 significant
# bits, so t·_PI_HI is exact for |t| < 2²⁰ and φ − t·π keeps φ's digits near ±π/2
_PI_HI = 3.14159265346825122834
_PI_LO = 1.215420101301238449864e-10


def quarter_period(m1: float) -> float:
    """K(m) = F(π/2 | m), from m₁ = 1 − m (infinite on the separatrix, m₁ = 0)."""
    return float(np.inf) if m1 == 0.0 else float(ellipkm1(m1))


def _agm_ratios(m1: float) -> tuple[NDArray[np.float64], float]:
    """The ratios cₙ/aₙ of the AGM started from (1, √m₁, √m) and 2ᴺ a_N."""
    a, b, c = 1.0, np.sqrt(m1), np.sqrt(1.0 - m1)
    ratios = []
    scale = 1.0
    for _ in range(_MAX_AGM_STEPS):
        if c <= 1e-17 * a:
            break
        a, b, c = 0.5 * (a + b), np.sqrt(a * b), 0.5 * (a - b)
        ratios.append(c / a)
        scale *= 2.0
    return np.asarray(ratios), scale * a


def _amplitude_small(v: NDArray[np.float64], m1: float) -> NDArray[np.float64]:
    """The amplitude am v for 0 ≤ v ≤ K/2 by the AGM's backward recursion (A&S 16.4.3)."""
    ratios, scale = _agm_ratios(m1)
    phi = scale * v
    for r in ratios[::-1]:
        phi = 0.5 * (phi + np.arcsin(r * np.sin(phi)))
    return phi


def _reduced(u: NDArray[np.float64], m1: float) -> tuple[NDArray[np.float64], ...]:
    """The reduction u = 2K·h + w with w in [−K, K]: (h, sn w, cn w, dn w, am w), each accurate near K."""
    big_k = quarter_period(m1)
    kp = np.sqrt(m1)
    half = np.round(u / (2 * big_k))
    w = u - 2 * big_k * half
    sign = np.where(w < 0, -1.0, 1.0)
    aw = np.abs(w)
    folded = aw > 0.5 * big_k
    v = np.where(folded, big_k - aw, aw)
    phi = _amplitude_small(v, m1)
    s, c = np.sin(phi), np.cos(phi)
    d = np.sqrt(c * c + m1 * s * s)
    sn = np.where(folded, c / d, s)
    cn = np.where(folded, kp * s / d, c)
    dn = np.where(folded, kp / d, d)
    am = np.where(folded, np.arctan2(c, kp * s), phi)
    return half, sign * sn, cn, dn, sign * am


def jacobi(
    u: ArrayLike, m1: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The Jacobi functions sn u, cn u, dn u and am u for the parameter m = 1 − m₁, any real u.

    Args:
        u: Arguments (any shape).
        m1: The complementary parameter 1 − m, in [0, 1].

    Returns:
        (sn, cn, dn, am), each of u's shape; am is continuous (am(u + 2K) = am u + π).
    """
    u = np.asarray(u, dtype=np.float64)
    _check(m1)
    if m1 == 0.0:  # the separatrix: no period
        sn, sech = np.tanh(u), 1.0 / np.cosh(u)
        return sn, sech, sech.copy(), np.arctan(np.sinh(u))
    half, sn, cn, dn, am = _reduced(u, m1)
    flip = np.where(np.mod(half, 2) == 1, -1.0, 1.0)
    return sn * flip, cn * flip, dn, am + half * np.pi


def _check(m1: float) -> None:
    if not 0.0 <= m1 <= 1.0:
        msg = f'jacobi: expected the complementary parameter m1 in [0, 1], found {m1!r}'
        raise ValueError(msg)


def _pi_reduced(n: float, s: NDArray[np.float64], c: NDArray[np.float64], m1: float):
    """Π(n; φ | m) for sin φ = s, cos φ = c, |φ| ≤ π/2 (Carlson)."""
    y = c * c + m1 * s * s
    return s * elliprf(c * c, y, 1.0) + n / 3 * s**3 * elliprj(c * c, y, 1.0, 1 - n * s * s)


def _pi_complete(n: float, m1: float) -> float:
    return float(elliprf(0.0, m1, 1.0) + n / 3 * elliprj(0.0, m1, 1.0, 1 - n))


def elliptic_pi_of_argument(n: float, u: ArrayLike, m1: float) -> NDArray[np.float64]:
    """Π(n; am u | m) = ∫₀^u dv / (1 − n sn² v), any real u, n < 1.

    Taken from sn and cn of the reduced argument rather than from am u: near u = K, where
    dΠ/dφ = 1/((1 − n sin²φ) dn) ≈ 1/√m₁, the amplitude's rounding would be amplified;
    cn of the folded argument keeps its relative digits.
    """
    u = np.asarray(u, dtype=np.float64)
    _check(m1)
    if m1 == 0.0:
        return _pi_reduced(n, np.tanh(u), 1.0 / np.cosh(u), m1)
    half, sn, cn, _, _ = _reduced(u, m1)
    part = _pi_reduced(n, sn, cn, m1)
    return part + 2 * half * _pi_complete(n, m1) if np.any(half) else part


def _reduce_by_pi(phi: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    turns = np.round(phi / np.pi)
    return turns, (phi - turns * _PI_HI) - turns * _PI_LO


def _f_reduced(s: NDArray[np.float64], c: NDArray[np.float64], m1: float) -> NDArray[np.float64]:
    """F(φ | m) for sin φ = s, cos φ = c, |φ| ≤ π/2 (Carlson)."""
    return s * elliprf(c * c, c * c + m1 * s * s, 1.0)


def argument(sn: ArrayLike, cn: ArrayLike, m1: float) -> NDArray[np.float64]:
    """The u in (−2K, 2K] with sn u ∝ ``sn`` and cn u ∝ ``cn`` (their ratio is what counts).

    Near u = ±K (sn ≈ ±1) the integral is taken over the complement K − |u|, found from the
    quarter-period identities, so its digits survive m₁ → 0.
    """
    sn = np.asarray(sn, dtype=np.float64)
    cn = np.asarray(cn, dtype=np.float64)
    norm = np.hypot(sn, cn)
    s, c = np.abs(sn) / norm, np.abs(cn) / norm
    kp = np.sqrt(m1)
    near_k = c < np.sqrt(kp) * s  # beyond K/2, where cn/sn = √k′
    if m1 == 0.0 or not np.any(near_k):
        v = _f_reduced(s, c, m1)
    else:
        big_k = quarter_period(m1)
        # the complement's amplitude: tan am(K − v) = cn v / (k′ sn v) ⇒ swap and scale
        nc = np.hypot(c, kp * s)
        v_far = big_k - _f_reduced(c / nc, kp * s / nc, m1)
        v = np.where(near_k, v_far, _f_reduced(s, c, m1))
    big_k = quarter_period(m1)
    u = np.where(cn < 0, 2 * big_k - v, v)
    return np.where(sn < 0, -u, u)


def elliptic_f(phi: ArrayLike, m1: float) -> NDArray[np.float64]:
    """F(φ | m) = ∫₀^φ dθ / √(1 − m sin²θ), any real φ, from m₁ = 1 − m.

    φ is reduced by π/2 in two-double arithmetic, φ = q·π/2 + r with |r| ≤ π/4, so that sin φ
    and cos φ keep their relative digits even where one of them is tiny (φ near an odd
    multiple of π/2, where F's slope 1/dn is as large as 1/√m₁).
    """
    phi = np.asarray(phi, dtype=np.float64)
    q = np.round(phi / (0.5 * np.pi))
    r = (phi - q * (0.5 * _PI_HI)) - q * (0.5 * _PI_LO)
    turns = np.round(0.5 * q)
    e = q - 2 * turns  # −1, 0 or 1: φ = turns·π + e·π/2 + r
    s = np.where(e == 0, np.sin(r), e * np.cos(r))
    c = np.where(e == 0, np.cos(r), -e * np.sin(r))
    base = argument(s, c, m1)
    return base + np.where(turns != 0, 2 * turns * quarter_period(m1), 0.0)


def elliptic_pi(n: float, phi: ArrayLike, m1: float) -> NDArray[np.float64]:
    """Π(n; φ | m) = ∫₀^φ dθ / ((1 − n sin²θ) √(1 − m sin²θ)), any real φ, n < 1.

    From m₁ = 1 − m; on the separatrix (m₁ = 0) φ must stay inside (−π/2, π/2).
    """
    turns, r = _reduce_by_pi(np.asarray(phi, dtype=np.float64))  # r in [−π/2, π/2]
    part = _pi_reduced(n, np.sin(r), np.cos(r), m1)
    return part + 2 * turns * _pi_complete(n, m1) if np.any(turns) else part


__all__ = [
    'argument',
    'elliptic_f',
    'elliptic_pi',
    'elliptic_pi_of_argument',
    'jacobi',
    'quarter_period',
]
