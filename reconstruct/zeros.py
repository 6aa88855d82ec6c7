"""Annex H zero finding: every zero of f on an interval, from a scan with exact derivatives.

The interval is scanned at a fixed step with f and f' evaluated together (forward automatic
differentiation, all scan points in one vectorized pass). A piece whose end derivatives share
a sign is monotone: a sign change brackets one zero. A piece whose end derivatives differ
holds one extremum (the step must be below the spacing of extrema); the extremum is located
(a zero of f', found by Brent's method: H.3.2's first-derivatives variant) and the piece
split in two monotone halves. An extremum that touches zero within the threshold is a double
zero (tangent cones). Brackets are refined by the two-point inverse-cubic Newton method of
H.3.2/H.3.3 (first derivatives only), with the secant fallback, the ×10 rebalancing and the
anti-stagnation rules, until |f| is below the threshold (ordinate convergence: a tenth of the
sensor's precision).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize_scalar

#: f(θ) → (f, f') for an array of θ.
FunctionWithDerivative = Callable[
    [NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]
]


def _eval1(fun: FunctionWithDerivative, t: float) -> tuple[float, float]:
    f, fp = fun(np.array([t]))
    return float(f[0]), float(fp[0])


def refine_zero(
    fun: FunctionWithDerivative,
    a: float,
    b: float,
    fa: float,
    fpa: float,
    fb: float,
    fpb: float,
    threshold: float,
    *,
    max_iter: int = 100,
) -> float | None:
    """Refine a bracketed zero of f between a and b.

    Implements annex H.3.2 with first derivatives: a two-point inverse cubic (Hermite) step
    through (f(a), a) and (f(b), b) with slopes 1/f'(a), 1/f'(b), a secant step when it leaves
    the bracket or a slope is too small, and bracket updates by sign. Returns the abscissa
    whose ordinate is within ``threshold`` of zero, or the last point if the bracket collapses.
    """
    eps = 1e-15
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0:
        return None
    t = 0.5 * (a + b)
    for _ in range(max_iter):
        ya, yb = fa, fb
        # Rebalance disproportionate ends: look for −y_b (or −y_a) instead of 0 for one step.
        if abs(ya) > 10 * abs(yb):
            ya, yb = ya + yb, yb + yb
        elif abs(yb) > 10 * abs(ya):
            ya, yb = ya + ya, yb + ya
        t = a - 1.0
        if abs(fpa) > eps and abs(fpb) > eps and yb != ya:
            r1 = (ya * fpa + yb * fpb) / (fpa * fpb)
            r2 = (b - a) * (ya + yb) / (yb - ya)
            t = (a * yb - b * ya - ya * yb * (r1 - r2) / (yb - ya)) / (yb - ya)
        if not (a <= t <= b) and yb != ya:
            t = (a * yb - b * ya) / (yb - ya)
        if not (a <= t <= b):
            t = 0.5 * (a + b)
        m = 0.5 * (a + b)
        delta = 1e-14 * max(1.0, abs(m))
        if t < a + delta:
            t = m if b - a < 1000 * delta else 0.999 * a + 0.001 * b
        elif t > b - delta:
            t = m if b - a < 1000 * delta else 0.001 * a + 0.999 * b
        f, fp = _eval1(fun, t)
        if abs(f) <= threshold:
            return t
        if (f < 0) == (fa < 0):
            a, fa, fpa = t, f, fp
        else:
            b, fb, fpb = t, f, fp
        if b - a <= 4 * delta:
            return t
    return t


def _extremum(fun: FunctionWithDerivative, a: float, b: float) -> float:
    """The zero of f' between a and b by Brent's method (annex H.3.2, first derivatives only).

    The ends are pulled inward where f' is not finite (a branch end of the family).
    """

    def fprime(x: float) -> float:
        return float(fun(np.array([x]))[1][0])

    lo, hi = a, b
    for _ in range(40):
        if np.isfinite(fprime(lo)):
            break
        lo += 1e-9 * (b - a) * 10
    for _ in range(40):
        if np.isfinite(fprime(hi)):
            break
        hi -= 1e-9 * (b - a) * 10
    flo, fhi = fprime(lo), fprime(hi)
    if np.isfinite(flo) and np.isfinite(fhi) and flo * fhi <= 0:
        try:
            return float(
                brentq(fprime, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            )
        except ValueError:
            pass  # f' undefined somewhere inside: locate the extremum of f itself
    sign = 1.0 if (np.isfinite(flo) and flo < 0) or (np.isfinite(fhi) and fhi > 0) else -1.0
    res = minimize_scalar(
        lambda x: sign * float(fun(np.array([x]))[0][0]),
        bounds=(a, b),
        method='bounded',
        options={'xatol': 1e-13},
    )
    return float(res.x)


def find_zeros(
    fun: FunctionWithDerivative,
    lo: float,
    hi: float,
    threshold: float,
    *,
    step: float = 2 * np.pi / 720,
) -> list[float]:
    """Every zero of f on [lo, hi], in increasing order (duplicates within 1e-12 merged).

    Args:
        fun: f and f' at an array of abscissas (vectorized).
        lo: Lower bound.
        hi: Upper bound (hi ≥ lo).
        threshold: Convergence threshold on |f|.
        step: Scan step; must be smaller than the spacing between two extrema of f.

    Returns:
        The zeros.
    """
    if not hi > lo:
        return []
    n = max(2, int(np.ceil((hi - lo) / step)) + 1)
    t = np.linspace(lo, hi, n)
    f, fp = fun(t)
    f, fp = np.array(f, dtype=np.float64), np.array(fp, dtype=np.float64)
    # Where branches of a family meet (an arccos at ±1) the derivative is infinite: keep its
    # sign from a one-sided difference just inside the interval, so extrema are still found.
    bad = ~np.isfinite(fp) & np.isfinite(f)
    if bad.any():
        delta = 1e-7 * (hi - lo) / (n - 1)
        inward = np.where(t[bad] >= hi, -delta, delta)
        f_in, _ = fun(t[bad] + inward)
        slope = (f_in - f[bad]) / inward
        fp[bad] = np.where(
            np.isfinite(slope), slope * 1e6, fp[bad]
        )  # steep: scale up, sign is what counts
    zeros: list[float] = []
    finite = np.isfinite(f)
    for k in range(n - 1):
        a, b = float(t[k]), float(t[k + 1])
        fa, fb, fpa, fpb = float(f[k]), float(f[k + 1]), float(fp[k]), float(fp[k + 1])
        if not (finite[k] and finite[k + 1]):
            continue
        if abs(fa) <= threshold:
            zeros.append(a)
        if np.isfinite(fpa) and np.isfinite(fpb) and fpa * fpb < 0:
            # One extremum inside: split at it (a zero of f').
            m = _extremum(fun, a, b)
            fm, fpm = _eval1(fun, m)
            if abs(fm) <= threshold:
                zeros.append(m)  # a double zero (tangency)
                continue
            for (x0, y0, d0), (x1, y1, d1) in (
                ((a, fa, fpa), (m, fm, fpm)),
                ((m, fm, fpm), (b, fb, fpb)),
            ):
                if y0 * y1 < 0:
                    z = refine_zero(fun, x0, x1, y0, d0, y1, d1, threshold)
                    if z is not None:
                        zeros.append(z)
        elif fa * fb < 0:
            z = refine_zero(fun, a, b, fa, fpa, fb, fpb, threshold)
            if z is not None:
                zeros.append(z)
    if n >= 2 and finite[-1] and abs(float(f[-1])) <= threshold:
        zeros.append(float(t[-1]))
    zeros.sort()
    merged: list[float] = []
    for z in zeros:
        if not merged or z - merged[-1] > 1e-9 * max(1.0, abs(z)):
            merged.append(z)
    return merged


__all__ = ['find_zeros', 'refine_zero']
