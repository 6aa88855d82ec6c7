"""The error covariance of three-setpoint solutions, from the sensors' precisions.

The error of a solution R̂ (``body_from_gcrf``) is the small rotation δθ with
R_true = (I − [δθ]×) R̂, body axes, as in the filter (``reconstruct.attitude_filter``).

A geometric sensor j reads v_j = h_j(R) + n_j. The solution meets h(R̂) = v, so to first
order J δθ = −n with J_j = ∂h_j(exp(−δθ) R̂)/∂δθ (central differences of the sensor's own
measurement model, over all epochs at once).

A kinematic sensor (a rate gyro of axis a) reads the body rate between the previous epoch
and this one, a·ω + n: with body_k = exp(−ω Δt) body_{k−1} and E = R̂_k R̂_{k−1}ᵀ,
a·(δθ_k − E δθ_{k−1}) = −n Δt. Its solution's error is therefore carried from epoch to epoch:
with M the rows [J_geometric; aᵀ], Σ the noises (σ² for an angle, (σ Δt)² for a rate) and B
the rows [0; aᵀ E],

    P_k = M⁻¹ (Σ + B P_{k−1} Bᵀ) M⁻ᵀ,

a random walk about the gyro's axis: a mixed law's yaw drifts, and its covariance says how
fast. A residual gyro bias β (its variance given) adds −β Δt to the rate row, carried as a
constant state beside δθ: its integral, a drift growing linearly, is in the covariance too. A purely geometric law has P_k = J⁻¹ Σ J⁻ᵀ at each epoch on its own.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.filter_measurements import QuaternionMeasurements, wrap_angle
from reconstruct.pass_resolution import AttitudeSeries
from sensors.scene import Scene
from sensors.sensor import Sensor, SensorKind

#: Rotation step of the finite differences, rad.
STEP = 1e-6
#: Above this condition number of M the solution's covariance is left undefined (NaN).
MAX_CONDITION = 1e8


def geometric_jacobian(
    sensor: Sensor, scene: Scene, body_from_gcrf: Rotation
) -> NDArray[np.float64]:
    """∂value/∂δθ of a geometric sensor at each epoch, (N, 3) (central differences)."""
    cols = []
    for i in range(3):
        e = np.zeros(3)
        e[i] = STEP
        plus = sensor.measure(scene, Rotation.from_rotvec(-e) * body_from_gcrf)
        minus = sensor.measure(scene, Rotation.from_rotvec(e) * body_from_gcrf)
        cols.append(wrap_angle(np.asarray(plus) - np.asarray(minus)) / (2 * STEP))
    return np.stack(cols, axis=1)


def solution_covariance(
    sensors: Sequence[Sensor],
    scene: Scene,
    body_from_gcrf_xyzw: NDArray[np.float64],
    *,
    initial_covariance: NDArray[np.float64] | None = None,
    bias_variance: NDArray[np.float64] | None = None,
    backend: str = 'compiled',
) -> NDArray[np.float64]:
    """The covariance of each solution's error (see the module), rad², (N, 3, 3).

    Args:
        sensors: The three control sensors; each one's ``precision`` is its 1σ (rad, or rad/s
            for a rate gyro).
        scene: The solutions' epochs.
        body_from_gcrf_xyzw: The solutions, (N, 4) (NaN rows: none).
        initial_covariance: With kinematic sensors: the covariance of the attitude the first
            solution started from (zero by default).
        bias_variance: Per control sensor, the variance of a rate gyro's residual bias
            ((rad/s)², after whatever correction its readings had; ignored for geometric
            sensors): a constant error whose integral the solutions carry.
        backend: ``compiled`` (numba) or ``numpy`` (the reference) for the recursion.

    Returns:
        (N, 3, 3); NaN where there is no solution, where the three setpoints are nearly
        dependent, and, with a kinematic sensor, after the first epoch without a solution
        (the chain the error is carried along is broken there).
    """
    q = np.asarray(body_from_gcrf_xyzw, dtype=np.float64)
    n = q.shape[0]
    out = np.full((n, 3, 3), np.nan)
    ok = np.all(np.isfinite(q), axis=1)
    if not ok.any():
        return out
    kinematic = [s.kind == SensorKind.KINEMATIC for s in sensors]
    att = Rotation.from_quat(np.where(ok[:, None], q, [0.0, 0.0, 0.0, 1.0]))
    rows = np.empty((n, 3, 3))
    noise = np.empty((n, 3))
    steps = np.diff(scene.t_ns) * 1e-9
    # the first solution's interval from the attitude it started from: the usual one
    dt = np.r_[steps[:1] if steps.size else [0.0], steps]
    for j, sensor in enumerate(sensors):
        if kinematic[j]:
            rows[:, j] = sensor.axis_body()
            noise[:, j] = (sensor.precision * dt) ** 2
        else:
            rows[:, j] = geometric_jacobian(sensor, scene, att)
            noise[:, j] = sensor.precision**2
    cond = np.full(n, np.inf)
    cond[ok] = np.linalg.cond(rows[ok])
    usable = ok & (cond < MAX_CONDITION)
    inv = np.full((n, 3, 3), np.nan)
    inv[usable] = np.linalg.inv(rows[usable])
    if not any(kinematic):
        out[usable] = np.einsum('nij,nj,nkj->nik', inv[usable], noise[usable], inv[usable])
        return out
    # the error carried from epoch to epoch by the kinematic rows (a short recursion), with
    # each gyro's residual bias β as a constant: x = [δθ, β], β entering as −β Δt
    kin = np.flatnonzero(kinematic).astype(np.int64)
    x0 = np.zeros((3 + kin.size, 3 + kin.size))
    if initial_covariance is not None:
        x0[:3, :3] = initial_covariance
    if bias_variance is not None:
        x0[3:, 3:] = np.diag(np.asarray(bias_variance, dtype=np.float64)[kin])
    carry = carry_compiled if backend == 'compiled' else carry_reference
    carried = carry(inv, rows, att.as_matrix(), kin, dt, noise, x0, usable)
    return carried


def carry_reference(
    inv: NDArray, rows: NDArray, m: NDArray, kin: NDArray, dt: NDArray, noise: NDArray,
    x0: NDArray, usable: NDArray,
) -> NDArray[np.float64]:  # fmt: skip
    """The recursion of the module over the epochs (numpy; the compiled kernel's reference)."""
    n, nb = rows.shape[0], kin.size
    out = np.full((n, 3, 3), np.nan)
    x = x0.copy()
    for k in range(n):
        if not usable[k]:
            break
        e = m[k] @ m[k - 1].T if k > 0 else np.eye(3)
        a = np.zeros((3, 3 + nb))  # the right-hand side's dependence on [δθ_{k−1}, β]
        for col, j in enumerate(kin):
            a[j, :3] = rows[k, j] @ e
            a[j, 3 + col] = -dt[k]
        g = inv[k] @ a
        x_next = np.empty_like(x)
        x_next[:3, :3] = g @ x @ g.T + inv[k] @ np.diag(noise[k]) @ inv[k].T
        x_next[:3, 3:] = g @ x[:, 3:]
        x_next[3:, :3] = x_next[:3, 3:].T
        x_next[3:, 3:] = x[3:, 3:]
        x = x_next
        out[k] = x[:3, :3]
    return out


def carry_compiled(
    inv: NDArray, rows: NDArray, m: NDArray, kin: NDArray, dt: NDArray, noise: NDArray,
    x0: NDArray, usable: NDArray,
) -> NDArray[np.float64]:  # fmt: skip
    """``carry_reference`` compiled (numba): the same arithmetic, no Python per epoch."""
    from reconstruct.covariance_kernel import carry_loop

    return carry_loop(
        np.ascontiguousarray(inv), np.ascontiguousarray(rows), np.ascontiguousarray(m),
        kin, np.ascontiguousarray(dt), np.ascontiguousarray(noise), np.ascontiguousarray(x0),
        np.ascontiguousarray(usable),
    )  # fmt: skip


def as_filter_measurements(
    series: AttitudeSeries,
    covariance: NDArray[np.float64],
    grid_t_ns: NDArray[np.int64],
    *,
    name: str = 'three_setpoint',
) -> QuaternionMeasurements:
    """The solutions as a quaternion measurement of the attitude filter, on its epochs.

    Only solved epochs with a covariance become readings (an ambiguous one might be the wrong
    branch); ``grid_t_ns`` must contain the series' epochs. The filter's rate gyro must not
    be among the controls, nor the controls among the filter's own sensors: either would
    count the same readings twice.

    Raises:
        ValueError: When a solution's epoch is not on the grid.
    """
    from reconstruct.status import SolutionStatus

    rows = np.searchsorted(grid_t_ns, series.t_ns)
    rows = np.minimum(rows, grid_t_ns.size - 1)
    if not np.array_equal(grid_t_ns[rows], series.t_ns):
        msg = f'{name}: expected every solution epoch on the filter grid, found some off it'
        raise ValueError(msg)
    keep = (series.status == SolutionStatus.SOLVED) & np.all(np.isfinite(covariance), axis=(1, 2))
    q = np.full((grid_t_ns.size, 4), np.nan)
    cov = np.full((grid_t_ns.size, 3, 3), np.nan)
    q[rows[keep]] = series.body_from_gcrf_xyzw[keep]
    cov[rows[keep]] = covariance[keep]
    return QuaternionMeasurements(name, q, cov)


__all__ = [
    'MAX_CONDITION',
    'STEP',
    'as_filter_measurements',
    'geometric_jacobian',
    'solution_covariance',
]
