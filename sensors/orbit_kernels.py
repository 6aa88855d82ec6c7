"""Compiled evaluation of a DOP853 dense output at many epochs (numba, cached).

scipy's ``OdeSolution`` evaluates its interpolants one step at a time from Python, about
0.5 µs per epoch at a million epochs; this loop evaluates the same polynomials (those of
``scipy.integrate._ivp.rk.Dop853DenseOutput``) in one pass, so the values are the integrator's
own to rounding.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def dop853_dense(ts, t_old, h, y_old, f, xi):
    """States (N, D) at xi from S steps: boundaries ts (S + 1,), increasing or decreasing.

    Per step: start ``t_old`` (S,), length ``h`` (S,), start state ``y_old`` (S, D) and the
    interpolant's coefficients ``f`` (S, 7, D). With x = (t − t_old)/h the state is
    y_old + x(F₀ + (1 − x)(F₁ + x(F₂ + (1 − x)(F₃ + …)))), as scipy computes it.
    """
    n = xi.size
    s_count = t_old.size
    d = y_old.shape[1]
    order = f.shape[1]
    out = np.empty((n, d))
    sign = 1.0 if ts[-1] >= ts[0] else -1.0
    k = 0
    for i in range(n):
        t = xi[i] * sign
        if not (ts[k] * sign <= t <= ts[k + 1] * sign):
            lo, hi = 0, s_count - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if ts[mid] * sign <= t:
                    lo = mid
                else:
                    hi = mid - 1
            k = lo
        x = (xi[i] - t_old[k]) / h[k]
        for j in range(d):
            y = 0.0
            for p in range(order - 1, -1, -1):
                y += f[k, p, j]
                if (order - 1 - p) % 2 == 0:
                    y *= x
                else:
                    y *= 1.0 - x
            out[i, j] = y + y_old[k, j]
    return out


__all__ = ['dop853_dense']
