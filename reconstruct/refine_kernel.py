"""The block shortcut's Gauss–Newton, compiled with numba, one epoch at a time.

The same step as ``block_shortcut.refine_geometric`` (the numpy reference the tests compare
with): residuals arccos(v·a) − μ of the three cones at the rotated targets, rows (v ∧ a)/sin,
the 3×3 system solved by Cramer's rule, the correction applied as exp(δ) on the left. Each
epoch stops at its own convergence.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reconstruct.chain_kernel import cone_residual, solve3


@njit(cache=True)
def refine_loop(q_in, targets, axes, halves, tolerance, iterations):
    """Gauss–Newton per epoch; returns (q, residuals, correction angle, condition)."""
    k_count = q_in.shape[0]
    q_out = np.empty((k_count, 4))
    res_out = np.empty((k_count, 3))
    corr = np.empty(k_count)
    cond = np.empty(k_count)
    rows = np.empty((3, 3))
    res = np.empty(3)
    for k in range(k_count):
        qx, qy, qz, qw = q_in[k, 0], q_in[k, 1], q_in[k, 2], q_in[k, 3]
        tot0 = tot1 = tot2 = 0.0
        det = 0.0
        for step in range(iterations + 1):
            worst = 0.0
            for j in range(3):
                r = cone_residual(qx, qy, qz, qw, targets[k, j], axes[k, j], halves[k, j], rows[j])
                res[j] = r
                worst = max(worst, abs(r))
            d0, d1, d2, det = solve3(rows, res)  # Cramer's rule
            if step == iterations or worst <= tolerance or det == 0.0:
                break
            angle = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            f = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
            dx, dy, dz, dw = d0 * f, d1 * f, d2 * f, np.cos(0.5 * angle)
            nx = dw * qx + qw * dx + (dy * qz - dz * qy)
            ny = dw * qy + qw * dy + (dz * qx - dx * qz)
            nz = dw * qz + qw * dz + (dx * qy - dy * qx)
            nw = dw * qw - (dx * qx + dy * qy + dz * qz)
            n_inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
            qx, qy, qz, qw = nx * n_inv, ny * n_inv, nz * n_inv, nw * n_inv
            tot0 += d0
            tot1 += d1
            tot2 += d2
        q_out[k, 0], q_out[k, 1], q_out[k, 2], q_out[k, 3] = qx, qy, qz, qw
        res_out[k, 0], res_out[k, 1], res_out[k, 2] = res[0], res[1], res[2]
        corr[k] = np.sqrt(tot0 * tot0 + tot1 * tot1 + tot2 * tot2)
        cond[k] = 1.0 / abs(det) if det != 0.0 else np.inf
    return q_out, res_out, corr, cond


__all__ = ['refine_loop']
