"""The recursion of ``solution_covariance`` for laws with rate gyros, compiled with numba.

The same arithmetic as ``solution_covariance.carry_reference`` (the tests compare them): per
epoch, the rows' dependence on the previous error and the biases, and the covariance of
[δθ, β] carried on.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.kernel_copies import put1, put2


@njit(cache=True)
def carry_loop(inv, rows, m, kin, dt, noise, x0, usable):
    """(N, 3, 3) covariances, NaN from the first unusable epoch on."""
    n = rows.shape[0]
    nb = kin.size
    size = 3 + nb
    out = np.full((n, 3, 3), np.nan)
    x = x0.copy()
    e = np.eye(3)
    for k in range(n):
        if not usable[k]:
            break
        if k > 0:
            e = m[k] @ np.ascontiguousarray(m[k - 1].T)
        a = np.zeros((3, size))
        for col in range(nb):
            j = kin[col]
            put1(a[j, :3], rows[k, j] @ e)
            a[j, 3 + col] = -dt[k]
        g = inv[k] @ a
        s = inv[k] @ np.diag(noise[k]) @ np.ascontiguousarray(inv[k].T)
        x_next = np.empty((size, size))
        put2(x_next[:3, :3], g @ x @ np.ascontiguousarray(g.T) + s)
        top = g @ np.ascontiguousarray(x[:, 3:])
        put2(x_next[:3, 3:], top)
        put2(x_next[3:, :3], top.T)
        put2(x_next[3:, 3:], x[3:, 3:])
        x = x_next
        put2(out[k], x[:3, :3])
    return out


__all__ = ['carry_loop']
