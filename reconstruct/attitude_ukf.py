"""Unscented variant of the attitude filter, on filterpy's ``UnscentedKalmanFilter``.

Quaternion-aware in the USQUE way: the filter's state is the error state x = [δθ, b] about a
nominal attitude q̂ (R = (I − [δθ]×) R̂, as in the MEKF); sigma points are drawn in those
error coordinates (Merwe's scaled points), each is turned into an attitude exp(−δθᵢ) ⊗ q̂ and
propagated with the gyro, and the propagated points are expressed again as rotation vectors
about the propagated nominal (``fx``). Means of rotation vectors are taken by a custom
``x_mean_fn`` that averages them about the sigma-point centre, residuals by ``residual_x``;
after each step the mean attitude error is folded into the nominal and reset to zero, so the
error coordinates stay small. Measurements are the MEKF's (``reconstruct.filter_measurements``):
unit vectors; quaternions, as −rotvec(q_m ⊗ q̂⁻¹) against the points' δθ; dihedral angle
pairs, with residuals wrapped to [−π, π). Disturbed readings are skipped, as in the MEKF;
the UKF has no χ² gate.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from numpy.typing import NDArray

from reconstruct.attitude_filter import FilterSettings
from reconstruct.filter_measurements import (
    KIND_QUATERNION,
    KIND_VECTOR,
    Measurement,
    pack,
    wrap_angle,
)
from sensors.quaternions import compose_xyzw, rotate_xyzw, rotvec_from_xyzw, xyzw_from_rotvec

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def _points_attitudes(q_nominal: NDArray, dtheta: NDArray) -> NDArray:
    """exp(−δθᵢ) ⊗ q̂ for each row of δθ."""
    return compose_xyzw(xyzw_from_rotvec(-dtheta), np.broadcast_to(q_nominal, (len(dtheta), 4)))


def run_ukf(
    t_ns: NDArray[np.int64],
    gyro_body: NDArray[np.float64],
    measurements: list[Measurement],
    q0_xyzw: NDArray[np.float64],
    *,
    settings: FilterSettings | None = None,
    alpha: float = 1e-2,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The unscented filter over a pass (same inputs as ``run_mekf``).

    Returns:
        (q (N, 4) ``body_from_ref``, bias (N, 3) rad/s, covariance (N, 6, 6)).
    """
    s = settings or FilterSettings()
    if s.scale_factor or s.misalignment:
        msg = 'run_ukf: estimates attitude and gyro bias only; use run_mekf for gyro calibration'
        raise ValueError(msg)
    n = len(t_ns)
    dts = np.diff(np.asarray(t_ns, np.int64)) * 1e-9
    state = {
        'q': np.asarray(q0_xyzw, float) / np.linalg.norm(q0_xyzw),
        'q_next': None,
        'w': np.zeros(3),
        'dt': 0.0,
    }

    def fx(x, dt):
        # propagate one sigma point: attitude exp(−δθ) q̂ with the gyro minus its bias
        q = _points_attitudes(state['q'], x[None, :3])[0]
        w = state['w'] - x[3:]
        q = compose_xyzw(xyzw_from_rotvec(-w * dt)[None], q[None])[0]
        # back to error coordinates about the propagated nominal
        d = -rotvec_from_xyzw(compose_xyzw(q[None], state['q_next'][None] * _CONJ))[0]
        return np.concatenate([d, x[3:]])

    packed = pack(measurements, n)

    def vector_hx(r):
        def hx(x):
            return rotate_xyzw(_points_attitudes(state['q'], x[None, :3]), r[None])[0]

        return hx

    def pair_hx(r, planes):
        def hx(x):
            u = rotate_xyzw(_points_attitudes(state['q'], x[None, :3]), r[None])[0]
            return np.array([np.arctan2(u @ planes[1], u @ planes[0]),
                             np.arctan2(u @ planes[3], u @ planes[2])])  # fmt: skip

        return hx

    def rotation_hx(x):
        # a point's attitude exp(−δθ) ⊗ q̂ seen as −rotvec(q ⊗ q̂⁻¹) = δθ: linear in the state
        return x[:3].copy()

    def angle_residual(a, b):
        return wrap_angle(np.asarray(a) - np.asarray(b))

    points = MerweScaledSigmaPoints(6, alpha=alpha, beta=2.0, kappa=0.0)
    ukf = UnscentedKalmanFilter(dim_x=6, dim_z=3, dt=0.1, hx=rotation_hx, fx=fx, points=points)
    ukf.x = np.zeros(6)
    ukf.P = np.diag([s.initial_attitude_sigma**2] * 3 + [s.initial_bias_sigma**2] * 3)
    q_out, b_out, p_out = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 6, 6))
    bias = np.zeros(3)

    def reset():
        # fold the mean error into the nominal; the error state restarts at zero, and the
        # sigma points are drawn again about it (the next update must not see stale points)
        state['q'] = _points_attitudes(state['q'], ukf.x[None, :3])[0]
        ukf.x[:3] = 0.0
        ukf.sigmas_f = points.sigma_points(ukf.x, ukf.P)

    for k in range(n):
        if k > 0:
            dt = dts[k - 1]
            state['w'] = gyro_body[k - 1]
            # the nominal's propagation with the mean bias: the centre the points return to
            bias = ukf.x[3:].copy()
            state['q_next'] = compose_xyzw(
                xyzw_from_rotvec(-(state['w'] - bias) * dt)[None], state['q'][None]
            )[0]
            g2, b2 = s.gyro_noise**2, s.bias_walk**2
            ukf.Q = np.block(
                [
                    [np.eye(3) * (g2 * dt + b2 * dt**3 / 3), -np.eye(3) * b2 * dt**2 / 2],
                    [-np.eye(3) * b2 * dt**2 / 2, np.eye(3) * b2 * dt],
                ]
            )
            ukf.predict(dt=dt)
            state['q'] = state['q_next']
            reset()
        for i in range(len(measurements)):
            if packed.usable[i, k] != 0:
                continue
            z, rm = packed.z[i, k], packed.covariance[i, k]
            if packed.kind[i] == KIND_VECTOR:
                ukf.residual_z = np.subtract
                ukf.update(z[:3], R=rm, hx=vector_hx(packed.reference[i, k]))
            elif packed.kind[i] == KIND_QUATERNION:
                ukf.residual_z = np.subtract
                y = -rotvec_from_xyzw(compose_xyzw(z, state['q'] * _CONJ))
                ukf.update(y, R=rm, hx=rotation_hx)
            else:
                ukf.residual_z = angle_residual
                hx = pair_hx(packed.reference[i, k], packed.planes[i])
                ukf.update(z[:2], R=rm[:2, :2], hx=hx)
            reset()
        q_out[k], b_out[k], p_out[k] = state['q'], ukf.x[3:], ukf.P
    return q_out, b_out, p_out


__all__ = ['run_ukf']
