"""Annex H zero finding: every zero of f on an interval, from a scan with exact derivatives.

The interval is scanned at a fixed step with f and f' evaluated together (forward automatic
differentiation, all scan points in one vectorized pass). A piece whose end derivatives share
a sign is monotone: a sign change brackets one zero. A piece whose end derivatives differ holds
one extremum (the step must be below the spacing of extrema, H.2.1): with ends of opposite
signs it still holds exactly one zero; a maximum with both ends positive or a minimum with both
ends negative holds none; otherwise the extremum is located (a zero of f', by regula falsi with
the Illinois modification) and the piece split in two monotone halves. An extremum that touches
zero within the threshold is a double zero (tangent cones). Brackets are refined by the
two-point inverse-cubic Newton method of H.3.2/H.3.3 (first derivatives only), with the secant
fallback, the ×10 rebalancing and the anti-stagnation rules, until |f| is below the threshold
(ordinate convergence: a tenth of the sensor's precision). Every bracket and every extremum of
an interval is iterated in lockstep, one vectorized evaluation of f per iteration.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

#: f(θ) → (f, f') for an array of θ.
FunctionWithDerivative = Callable[
    [NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]
]


def _hermite_steps(a, b, ya, yb, da, db):
    """One H.3.2 step for many brackets: two-point inverse cubic, secant fallback, anti-stagnation."""
    # Rebalance disproportionate ends: look for −y_b (or −y_a) instead of 0 for this step.
    big_a = np.abs(ya) > 10 * np.abs(yb)
    big_b = np.abs(yb) > 10 * np.abs(ya)
    ya2 = np.where(big_a, ya + yb, np.where(big_b, ya + ya, ya))
    yb2 = np.where(big_a, yb + yb, np.where(big_b, yb + ya, yb))
    with np.errstate(all='ignore'):
        r1 = (ya2 * da + yb2 * db) / (da * db)
        r2 = (b - a) * (ya2 + yb2) / (yb2 - ya2)
        t = (a * yb2 - b * ya2 - ya2 * yb2 * (r1 - r2) / (yb2 - ya2)) / (yb2 - ya2)
        secant = (a * yb2 - b * ya2) / (yb2 - ya2)
    usable = (np.abs(da) > 1e-15) & (np.abs(db) > 1e-15) & np.isfinite(t) & (t >= a) & (t <= b)
    t = np.where(usable, t, secant)
    t = np.where(np.isfinite(t) & (t >= a) & (t <= b), t, 0.5 * (a + b))
    m = 0.5 * (a + b)
    delta = 1e-14 * np.maximum(1.0, np.abs(m))
    narrow = b - a < 1000 * delta
    t = np.where(t < a + delta, np.where(narrow, m, 0.999 * a + 0.001 * b), t)
    return np.where(t > b - delta, np.where(narrow, m, 0.001 * a + 0.999 * b), t)


def _refine_many(fun, a, b, fa, da, fb, db, threshold, max_iter=100):
    """Annex H.3.2/H.3.3 refinement of many bracketed zeros of f at once (lockstep iterations)."""
    a, b, fa, da, fb, db = (np.array(x, dtype=np.float64) for x in (a, b, fa, da, fb, db))
    out = np.full(a.shape, np.nan)
    active = np.ones(a.shape, dtype=bool)
    # Safeguard (as Brent's): a bracket that has not halved in two iterations is bisected —
    # the cubic steps crawl when an extremum inside the bracket bends f away (H.2.1 lets a
    # piece with an extremum and ends of opposite signs go to refinement as it is).
    width_before = np.full(a.shape, np.inf)
    width_last = b - a
    for _ in range(max_iter):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        t = _hermite_steps(a[idx], b[idx], fa[idx], fb[idx], da[idx], db[idx])
        slow = (b[idx] - a[idx]) > 0.5 * width_before[idx]
        t = np.where(slow, 0.5 * (a[idx] + b[idx]), t)
        width_before[idx] = np.where(slow, np.inf, width_last[idx])
        width_last[idx] = b[idx] - a[idx]
        f, fp = fun(t)
        f, fp = np.asarray(f, dtype=np.float64), np.asarray(fp, dtype=np.float64)
        done = np.abs(f) <= threshold
        left = (f < 0) == (fa[idx] < 0)
        a[idx] = np.where(left, t, a[idx])
        fa[idx] = np.where(left, f, fa[idx])
        da[idx] = np.where(left, fp, da[idx])
        b[idx] = np.where(left, b[idx], t)
        fb[idx] = np.where(left, fb[idx], f)
        db[idx] = np.where(left, db[idx], fp)
        # a bracket a few ulps wide cannot narrow further; wider ones keep iterating, since on
        # a steep branch (near a family's singular end) |f| still exceeds the threshold there
        collapsed = b[idx] - a[idx] <= 4 * np.spacing(np.maximum(1.0, np.abs(t)))
        finish = done | collapsed | ~np.isfinite(f)
        out[idx[finish]] = t[finish]
        active[idx[finish]] = False
    out[active] = 0.5 * (a[active] + b[active])
    return out


def _extrema_many(fun, a, b, da, db, max_iter=80):
    """Zeros of f' in many brackets at once (Illinois regula falsi, bisection where f' is undefined)."""
    a, b, da, db = (np.array(x, dtype=np.float64) for x in (a, b, da, db))
    out = np.full(a.shape, np.nan)
    active = np.ones(a.shape, dtype=bool)
    side = np.zeros(a.shape, dtype=np.int8)
    for _ in range(max_iter):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        with np.errstate(all='ignore'):
            t = (a[idx] * db[idx] - b[idx] * da[idx]) / (db[idx] - da[idx])
        mid = 0.5 * (a[idx] + b[idx])
        t = np.where(np.isfinite(t) & (t > a[idx]) & (t < b[idx]), t, mid)
        _, fp = fun(t)
        fp = np.asarray(fp, dtype=np.float64)
        undefined = ~np.isfinite(fp)
        t = np.where(undefined, mid, t)
        if undefined.any():
            _, fp_mid = fun(t[undefined])
            fp[undefined] = fp_mid
        left = (fp < 0) == (da[idx] < 0)
        # Illinois: halve the stale end's value when the same end is kept twice in a row.
        keep_b = left & (side[idx] == 1)
        keep_a = ~left & (side[idx] == -1)
        db[idx] = np.where(keep_b, 0.5 * db[idx], db[idx])
        da[idx] = np.where(keep_a, 0.5 * da[idx], da[idx])
        a[idx] = np.where(left, t, a[idx])
        da[idx] = np.where(left, fp, da[idx])
        b[idx] = np.where(left, b[idx], t)
        db[idx] = np.where(left, db[idx], fp)
        side[idx] = np.where(left, 1, -1)
        # The extremum only splits the piece; near it f is quadratic, so 1e-10 in abscissa puts
        # f within ~1e-20·f'' of its extreme value, far below any convergence threshold.
        finish = (
            (np.abs(fp) < 1e-13)
            | (b[idx] - a[idx] <= 1e-10 * np.maximum(1.0, np.abs(t)))
            | ~np.isfinite(fp)
        )
        out[idx[finish]] = t[finish]
        active[idx[finish]] = False
    out[active] = 0.5 * (a[active] + b[active])
    return out


def find_zeros(
    fun: FunctionWithDerivative,
    lo: float,
    hi: float,
    threshold: float,
    *,
    step: float = 2 * np.pi / 720,
) -> list[float]:
    """Every zero of f on [lo, hi], in increasing order (duplicates within 1e-9 merged).

    All brackets and all extrema of the scan are refined together, in lockstep vectorized
    iterations: one evaluation of f over every active bracket per iteration.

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
        fp[bad] = np.where(np.isfinite(slope), slope * 1e6, fp[bad])  # steep: the sign counts
    finite = np.isfinite(f)
    zeros = [t[finite & (np.abs(f) <= threshold)]]
    a, b = t[:-1], t[1:]
    fa, fb, da, db = f[:-1], f[1:], fp[:-1], fp[1:]
    valid = finite[:-1] & finite[1:]
    ext = valid & np.isfinite(da) & np.isfinite(db) & (da * db < 0)
    # H.2.1: a piece with one extremum and ends of opposite signs holds exactly one zero (a
    # bracket as it is); a maximum with both ends negative, or a minimum with both ends
    # positive, may hold two and needs its extremum; the other cases hold none.
    is_min = da < 0
    across = ext & (fa * fb < 0)
    search = ext & ((is_min & (fa > 0) & (fb > 0)) | (~is_min & (fa < 0) & (fb < 0)))
    mono = valid & ~ext & (fa * fb < 0) | across
    brackets = [(a[mono], b[mono], fa[mono], da[mono], fb[mono], db[mono])]
    if search.any():
        m = _extrema_many(fun, a[search], b[search], da[search], db[search])
        fm, fpm = fun(m)
        fm, fpm = np.asarray(fm, dtype=np.float64), np.asarray(fpm, dtype=np.float64)
        touch = np.abs(fm) <= threshold  # a double zero (tangency)
        zeros.append(m[touch])
        ea, eb, efa, efb, eda, edb = (
            a[search],
            b[search],
            fa[search],
            fb[search],
            da[search],
            db[search],
        )
        left = ~touch & (efa * fm < 0)
        right = ~touch & (fm * efb < 0)
        brackets.append((ea[left], m[left], efa[left], eda[left], fm[left], fpm[left]))
        brackets.append((m[right], eb[right], fm[right], fpm[right], efb[right], edb[right]))
    parts = [np.concatenate(x) for x in zip(*brackets, strict=True)]
    if parts[0].size:
        zeros.append(_refine_many(fun, *parts, threshold))
    found = np.sort(np.concatenate(zeros))
    found = found[np.isfinite(found)]
    merged: list[float] = []
    for z in found.tolist():
        if not merged or z - merged[-1] > 1e-9 * max(1.0, abs(z)):
            merged.append(z)
    return merged


__all__ = ['find_zeros']
