"""The extrapolation shortcut of MARMOTTES §5: geometric laws in vectorized blocks, others as chains.

From the last solved epoch the attitude is extrapolated over a block of following epochs
with the last rotation vector, then every prediction is corrected at once by Gauss–Newton
steps on the three cone residuals (the small rotation δ in ``Q = exp(δ) Q_pred``; the
derivative of angle(Q u, a) is −(Q u ∧ a)·δ / sin angle). An epoch is accepted when its
residuals are within the thresholds, the correction is one Gauss–Newton can be trusted with, the sensors, re-measured at the corrected attitude, read their
values and are usable, the three constraints are well conditioned (near a bifurcation the
full scan finds the merging solutions and reports the ambiguity), and the refined series has no
jump from one epoch to the next (a jump means Gauss–Newton slid onto another branch). The
block stops at the first epoch that fails; that epoch goes to the
full family scan, as MARMOTTES's shortcut hands over to the full resolution.

A law with kinematic setpoints ties each epoch to the one before it, so ``shortcut_chain``
solves its block as a chain, compiled (``chain_kernel``), with the same checks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.quaternions import (
    compose_xyzw,
    make_continuous,
    rotvec_from_xyzw,
    xyzw_from_rotvec,
)

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])

#: The largest correction of an extrapolated attitude Gauss–Newton is trusted with, rad.
MAX_CORRECTION = 0.3
#: A step between consecutive refined epochs larger than this many typical steps (and than
#: MIN_JUMP rad) is a jump to another branch.
JUMP_FACTOR = 20.0
MIN_JUMP = 2e-3
#: Rate changes (× step) below this never count as a kink, rad.
MIN_KINK = 1e-7
#: Stride of the coarse level of the block refinement, epochs.
COARSE_STRIDE = 32
#: Leading epochs of a block always predicted with the last step's rate.
LAST_RATE_EPOCHS = 32
#: Epochs whose constraints are worse conditioned go to the full scan, which reports ambiguity.
MAX_CONDITION = 1e4


def refine_geometric(
    predicted_xyzw: NDArray[np.float64],
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    half_angles: NDArray[np.float64],
    *,
    tolerance: float = 1e-13,
    iterations: int = 6,
    backend: str = 'compiled',
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Gauss–Newton on three cone residuals at K epochs at once.

    Args:
        predicted_xyzw: Starting attitudes ``body_from_gcrf``, quaternions (K, 4), scalar last.
        targets_gcrf: Inertial targets, (K, 3, 3) (epoch, setpoint, xyz).
        axes_body: Cone axes, (K, 3, 3).
        half_angles: Half-angles, (K, 3).
        tolerance: Stop when every residual is below this, radians.
        iterations: At most this many Gauss–Newton steps.
        backend: ``compiled`` (``refine_kernel``, each epoch to its own convergence) or
            ``numpy`` (all epochs in lockstep, vectorized: the reference).

    Returns:
        (corrected quaternions (K, 4), residuals (K, 3) rad, total correction angle (K,) rad,
        condition number of the constraints' Jacobian (K,)).
    """
    if backend == 'compiled':
        from reconstruct.refine_kernel import refine_loop

        return refine_loop(
            np.ascontiguousarray(predicted_xyzw, dtype=np.float64),
            np.ascontiguousarray(targets_gcrf, dtype=np.float64),
            np.ascontiguousarray(axes_body, dtype=np.float64),
            np.ascontiguousarray(half_angles, dtype=np.float64),
            float(tolerance),
            int(iterations),
        )
    # Structure of arrays: each component a contiguous (3 setpoints, K) or (K,) array, so every
    # operation below is one flat ufunc pass (the (K, 3, 3) layout spent most of its time in
    # strided slicing).
    qx, qy, qz, qw = (np.ascontiguousarray(predicted_xyzw[:, i]) for i in range(4))
    t = [np.ascontiguousarray(targets_gcrf[:, :, i].T) for i in range(3)]
    a = [np.ascontiguousarray(axes_body[:, :, i].T) for i in range(3)]
    half = np.ascontiguousarray(half_angles.T)
    total = np.zeros((3, qx.size))
    for step in range(iterations + 1):
        rows, res = _rows_and_residuals_soa((qx, qy, qz, qw), t, a, half)
        if step == iterations or float(np.abs(res).max()) <= tolerance:
            break
        # J δ = −res with J's rows −(v ∧ a)/sin, i.e. rows · δ = res: Cramer's rule.
        delta, _ = _solve3_soa(rows, res)
        qx, qy, qz, qw = _rotate_by(delta, qx, qy, qz, qw)
        total += delta
    # Conditioning of the three constraints: the rows are unit vectors, so |det| is 1 for three
    # orthogonal constraints and 0 at a bifurcation (two solutions merging, e.g. tangent cones),
    # where tiny residuals allow large attitude errors.
    _, det = _solve3_soa(rows, res)
    with np.errstate(divide='ignore'):
        condition = 1.0 / np.abs(det)
    q = np.stack([qx, qy, qz, qw], axis=1)
    return q, res.T.copy(), np.sqrt((total * total).sum(axis=0)), condition


def _rows_and_residuals_soa(q, t, a, half):
    """Rows (v ∧ a)/sin and residuals angle(v, a) − half, v = Q t; components (3, K)."""
    qx, qy, qz, qw = q
    tx, ty, tz = t
    # v = t + 2w (q × t) + 2 q × (q × t)
    ux = 2.0 * (qy * tz - qz * ty)
    uy = 2.0 * (qz * tx - qx * tz)
    uz = 2.0 * (qx * ty - qy * tx)
    vx = tx + qw * ux + (qy * uz - qz * uy)
    vy = ty + qw * uy + (qz * ux - qx * uz)
    vz = tz + qw * uz + (qx * uy - qy * ux)
    ax, ay, az = a
    cx = vy * az - vz * ay
    cy = vz * ax - vx * az
    cz = vx * ay - vy * ax
    sin = np.sqrt(cx * cx + cy * cy + cz * cz)
    res = np.arctan2(sin, vx * ax + vy * ay + vz * az) - half
    inv = 1.0 / np.maximum(sin, 1e-300)
    return (cx * inv, cy * inv, cz * inv), res


def _interpolate_nodes(
    node_t_ns: NDArray[np.int64], node_xyzw: NDArray[np.float64], t_ns: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Unit quaternions at ``t_ns`` by cubic Lagrange interpolation of the nodes' components.

    The nodes (one hemisphere, increasing times) are a few steps apart, so component-wise
    interpolation then normalization is accurate to the fourth order in the node spacing: a
    start that one Newton step finishes.
    """
    nodes = node_t_ns.size
    x = (node_t_ns - node_t_ns[0]) * 1e-9
    xi = (t_ns - node_t_ns[0]) * 1e-9
    degree = min(3, nodes - 1)
    seg = np.clip(np.searchsorted(node_t_ns, t_ns, side='right') - 1, 0, nodes - 2)
    first = np.clip(seg - (degree - 1) // 2, 0, nodes - 1 - degree)
    out = np.zeros((t_ns.size, 4))
    for j in range(degree + 1):
        weight = np.ones(t_ns.size)
        for m in range(degree + 1):
            if m != j:
                weight *= (xi - x[first + m]) / (x[first + j] - x[first + m])
        out += weight[:, None] * node_xyzw[first + j]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _extrapolate(
    start: Rotation, omega_body: NDArray[np.float64], dt: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Quaternions (K, 4) of ``start`` carried dt seconds on at the constant rate Ω (body)."""
    start_q = np.broadcast_to(start.as_quat(), (dt.size, 4))
    return compose_xyzw(xyzw_from_rotvec(-np.outer(dt, omega_body)), start_q)


def _worst_residual(q_xyzw, targets_gcrf, axes_body, half_angles) -> NDArray[np.float64]:
    """Largest |residual| of the three cones at each of K attitudes, rad."""
    q = tuple(np.ascontiguousarray(q_xyzw[:, i]) for i in range(4))
    t = [np.ascontiguousarray(targets_gcrf[:, :, i].T) for i in range(3)]
    a = [np.ascontiguousarray(axes_body[:, :, i].T) for i in range(3)]
    _, res = _rows_and_residuals_soa(q, t, a, half_angles.T)
    return np.abs(res).max(axis=0)


def _solve3_soa(rows, b):
    """Solve rows · x = b for K 3×3 systems (rows as components (3, K)); 0 where singular.

    Returns (x as (3, K), determinant (K,)).
    """
    rx, ry, rz = rows
    # cofactor vectors: c12 = r1 ∧ r2, c20 = r2 ∧ r0, c01 = r0 ∧ r1
    c = []
    for i, j in ((1, 2), (2, 0), (0, 1)):
        c.append(
            (
                ry[i] * rz[j] - rz[i] * ry[j],
                rz[i] * rx[j] - rx[i] * rz[j],
                rx[i] * ry[j] - ry[i] * rx[j],
            )
        )
    det = rx[0] * c[0][0] + ry[0] * c[0][1] + rz[0] * c[0][2]
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = 1.0 / det
        x = np.empty((3, det.size))
        for k in range(3):
            x[k] = (b[0] * c[0][k] + b[1] * c[1][k] + b[2] * c[2][k]) * inv
    x[~np.isfinite(x)] = 0.0
    return x, det


def _rotate_by(delta, qx, qy, qz, qw):
    """exp(δ) ⊗ q, renormalized; δ as (3, K) rad."""
    angle = np.sqrt((delta * delta).sum(axis=0))
    small = angle < 1e-6
    k = np.where(
        small, 0.5 - angle * angle / 48.0, np.sin(0.5 * angle) / np.where(small, 1.0, angle)
    )
    dx, dy, dz = delta[0] * k, delta[1] * k, delta[2] * k
    dw = np.cos(0.5 * angle)
    nx = dw * qx + qw * dx + (dy * qz - dz * qy)
    ny = dw * qy + qw * dy + (dz * qx - dx * qz)
    nz = dw * qz + qw * dz + (dx * qy - dy * qx)
    nw = dw * qw - (dx * qx + dy * qy + dz * qz)
    inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
    return nx * inv, ny * inv, nz * inv, nw * inv


def _continuous(
    start: Rotation,
    q: NDArray[np.float64],
    t0_ns: int,
    t_ns: NDArray[np.int64],
    first_predicted: NDArray[np.float64],
    first_dt: float,
    good: NDArray[np.bool_],
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """``good`` less the epochs where the refined series jumps or kinks; and the step rates.

    A jump to another solution branch shows as a step between consecutive epochs far larger
    than the motion's own steps, and a slide onto a branch that crosses ours (near a
    bifurcation the two are close) as a kink: a change of rate far larger than the motion's
    own. The first epoch's rate is compared with the extrapolation's (``first_predicted``,
    ``first_dt`` s after the start). Rates: −Ω, rad/s, per epoch.
    """
    chain = np.concatenate([start.as_quat()[None], q])
    rates = rotvec_from_xyzw(compose_xyzw(chain[1:], chain[:-1] * _CONJ))
    steps = np.linalg.norm(rates, axis=1)
    h = np.diff(np.concatenate([[t0_ns], t_ns])) * 1e-9
    rates /= np.where(h > 0, h, np.inf)[:, None]
    first = rotvec_from_xyzw(compose_xyzw(first_predicted[None], start.as_quat()[None] * _CONJ))
    previous = np.concatenate([first / max(first_dt, 1e-12), rates[:-1]])
    kinks = np.linalg.norm(rates - previous, axis=1) * h
    typical = np.median(steps[good]) if good.any() else 0.0
    typical_kink = np.median(kinks[good]) if good.any() else 0.0
    good = good & (steps <= max(JUMP_FACTOR * typical, MIN_JUMP))
    return good & (kinks <= max(JUMP_FACTOR * typical_kink, MIN_KINK)), rates


def shortcut_block(
    start: Rotation,
    omega_body: NDArray[np.float64],
    t0_ns: int,
    t_ns: NDArray[np.int64],
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    half_angles: NDArray[np.float64],
    thresholds: NDArray[np.float64],
    accept: Callable[[NDArray[np.int64], Rotation], NDArray[np.bool_]],
    mean_omega_body: NDArray[np.float64] | None = None,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Extrapolate from (start, Ω) at ``t0_ns`` over the block, refine, and keep the good prefix.

    ``mean_omega_body`` (rad/s, satellite frame), when given, is a second predictor rate: the
    mean rotation over the previous block.

    Returns:
        (number n of leading epochs accepted, their quaternions (n, 4), their residuals (n, 3),
        the mean rotation vector Ω over the step to each, satellite frame, rad/s (n, 3)).
    """
    dt = (t_ns - t0_ns) * 1e-9
    # Newton's last step squares the error: a hundredth of the threshold leaves ample margin.
    tolerance = float(thresholds.min()) * 1e-2
    # Coarse to fine: refine every COARSE_STRIDE-th epoch (and the last) from the extrapolation,
    # then start every epoch from the interpolation of its refined neighbours, which Newton's
    # quadratic convergence finishes in a step or two.
    k = dt.size
    coarse = np.unique(np.r_[0:k:COARSE_STRIDE, k - 1]) if k > 2 * COARSE_STRIDE else None
    pick = coarse if coarse is not None else np.arange(k)
    predicted_last_rate = _extrapolate(start, omega_body, dt[pick])
    predicted = predicted_last_rate.copy()
    if mean_omega_body is not None:
        # Two predictors: the last step's rate (right for short horizons) and the mean rate of
        # the last block (right for long ones when the motion oscillates about a steady
        # rotation). Past the first epochs each starts from whichever meets the setpoints
        # better. The first epochs keep the last rate: just after a bifurcation the two
        # branches are still close and only the extrapolated state tells them apart (§5);
        # by the time the mean predictor may be chosen, a slide onto the other branch is a
        # step the jump check sees.
        other = _extrapolate(start, mean_omega_body, dt[pick])
        sub = (targets_gcrf[pick], axes_body[pick], half_angles[pick])
        worse = _worst_residual(predicted, *sub) > _worst_residual(other, *sub)
        worse[pick < LAST_RATE_EPOCHS] = False
        predicted[worse] = other[worse]
    q, res, correction, condition = refine_geometric(
        predicted, targets_gcrf[pick], axes_body[pick], half_angles[pick], tolerance=tolerance
    )
    if coarse is not None:
        right = np.minimum(np.searchsorted(coarse, np.arange(k), side='right'), coarse.size - 1)
        left = np.maximum(right - 1, 0)
        start_fine = _interpolate_nodes(t_ns[coarse], make_continuous(q), t_ns)
        q, res, fine_correction, condition = refine_geometric(
            start_fine, targets_gcrf, axes_body, half_angles, tolerance=tolerance
        )
        correction = fine_correction + np.maximum(correction[left], correction[right])
        predicted_last_rate = _extrapolate(start, omega_body, dt[:1])
    good = (
        np.all(np.abs(res) <= thresholds[None, :], axis=1)
        & (correction < MAX_CORRECTION)
        & (condition < MAX_CONDITION)
    )
    good, rates = _continuous(start, q, t0_ns, t_ns, predicted_last_rate[0], dt[0], good)
    if good.any():
        rows = np.flatnonzero(good)
        ok = np.zeros_like(good)
        ok[rows] = accept(rows, Rotation.from_quat(q[rows]))
        good = ok
    bad = np.flatnonzero(~good)
    n = int(bad[0]) if bad.size else int(good.size)
    # exp(Ω h) = Q_prev · Q⁻¹: the mean rotation vector over each step is minus the rate above.
    return n, q[:n], res[:n], -rates[:n]


def shortcut_chain(
    start: Rotation,
    omega_body: NDArray[np.float64],
    t0_ns: int,
    t_ns: NDArray[np.int64],
    kinds: NDArray[np.int64],
    targets_gcrf: NDArray[np.float64],
    axes_body: NDArray[np.float64],
    values: NDArray[np.float64],
    thresholds: NDArray[np.float64],
    accept: Callable[[NDArray[np.int64], Rotation], NDArray[np.bool_]] | None,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The shortcut for a law with kinematic setpoints: ``chain_kernel`` epoch after epoch.

    ``kinds`` (3,): ``chain_kernel.GEOMETRIC`` or ``KINEMATIC`` per setpoint; ``values``
    (K, 3): half-angles (rad) or rates (rad/s); ``targets_gcrf`` rows of kinematic setpoints
    are unused. The chain's epochs pass the same jump and kink checks as a block's, then
    ``accept`` (the geometric sensors re-measured).

    Returns:
        As ``shortcut_block``: (n accepted, quaternions (n, 4), residuals (n, 3), Ω (n, 3)).
    """
    from reconstruct.chain_kernel import chain_loop

    h = np.diff(np.concatenate([[t0_ns], t_ns])) * 1e-9
    n, q, res, omega, _, _ = chain_loop(
        np.ascontiguousarray(start.as_quat(), dtype=np.float64),
        np.ascontiguousarray(omega_body, dtype=np.float64),
        h, np.ascontiguousarray(kinds, dtype=np.int64),
        np.ascontiguousarray(targets_gcrf, dtype=np.float64),
        np.ascontiguousarray(axes_body, dtype=np.float64),
        np.ascontiguousarray(values, dtype=np.float64),
        np.ascontiguousarray(thresholds, dtype=np.float64),
        6, MAX_CORRECTION, MAX_CONDITION,
    )  # fmt: skip
    q, res, omega = q[:n], res[:n], omega[:n]
    if n == 0:
        return 0, q, res, omega
    first = _extrapolate(start, omega_body, h[:1])[0]
    good, _ = _continuous(start, q, t0_ns, t_ns[:n], first, float(h[0]), np.ones(n, dtype=bool))
    if accept is not None and good.any():
        rows = np.flatnonzero(good)
        ok = np.zeros_like(good)
        ok[rows] = accept(rows, Rotation.from_quat(q[rows]))
        good = ok
    bad = np.flatnonzero(~good)
    m = int(bad[0]) if bad.size else n
    return m, q[:m], res[:m], omega[:m]


__all__ = [
    'COARSE_STRIDE',
    'JUMP_FACTOR',
    'LAST_RATE_EPOCHS',
    'MAX_CONDITION',
    'MAX_CORRECTION',
    'MIN_JUMP',
    'MIN_KINK',
    'refine_geometric',
    'shortcut_block',
    'shortcut_chain',
]
