"""The MEKF's steps against independent derivations: filterpy's KalmanFilter for the linear
algebra (transition, gain, Joseph update), finite differences for the Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import (
    FilterSettings,
    VectorMeasurements,
    _propagate,
    _update,
    rotation_matrix,
    run_mekf,
    skew,
)
from reconstruct.attitude_smoother import rts_smooth


def _state(seed=0):
    rng = np.random.default_rng(seed)
    q = Rotation.random(random_state=seed).as_quat()
    b = rng.normal(size=3) * 1e-3
    a = rng.normal(size=(6, 6)) * 0.01
    p = a @ a.T + np.eye(6) * 1e-4
    return q, b, p, rng


def test_propagation_covariance_is_filterpy_predict():
    q, b, p, rng = _state()
    s = FilterSettings(gyro_noise=2e-3, bias_walk=3e-5)
    w = rng.normal(size=3) * 0.05
    q1, b1, p1, phi = _propagate(q, b, p, w, 0.1, s)
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x, kf.P, kf.F = np.zeros(6), p.copy(), phi
    dt, g2, b2 = 0.1, s.gyro_noise**2, s.bias_walk**2
    kf.Q = np.block(
        [
            [np.eye(3) * (g2 * dt + b2 * dt**3 / 3), -np.eye(3) * b2 * dt**2 / 2],
            [-np.eye(3) * b2 * dt**2 / 2, np.eye(3) * b2 * dt],
        ]
    )
    kf.predict()
    assert np.allclose(p1, kf.P, rtol=1e-12, atol=1e-18)
    # the attitude turned by exp(−ω dt) in body axes, the bias unchanged
    expected = Rotation.from_rotvec(-(w - b) * 0.1) * Rotation.from_quat(q)
    assert (Rotation.from_quat(q1) * expected.inv()).magnitude() < 1e-14
    assert np.array_equal(b1, b)


def test_transition_matches_finite_differences_of_the_error_dynamics():
    q, b, p, rng = _state(1)
    s = FilterSettings()
    w, dt, eps = rng.normal(size=3) * 0.1, 0.05, 1e-7
    _, _, _, phi = _propagate(q, b, p, w, dt, s)
    q1, b1, _, _ = _propagate(q, b, p, w, dt, s)
    for j in range(6):
        d = np.zeros(6)
        d[j] = eps
        qp = (Rotation.from_rotvec(-d[:3]) * Rotation.from_quat(q)).as_quat()  # R = (I − [δθ]×) R
        qn, bn, _, _ = _propagate(qp, b + d[3:], p, w, dt, s)
        dtheta = -(Rotation.from_quat(qn) * Rotation.from_quat(q1).inv()).as_rotvec()
        col = np.concatenate([dtheta, bn - b1]) / eps
        assert np.allclose(col, phi[:, j], atol=2e-6)  # Φ12 to 2nd order: ~ |ω|² dt³ off


def test_update_is_filterpy_update_with_joseph_form():
    q, b, p, rng = _state(2)
    ref = np.array([0.3, -0.4, 0.866])
    ref /= np.linalg.norm(ref)
    z = rotation_matrix(q) @ ref + rng.normal(size=3) * 0.01
    z /= np.linalg.norm(z)
    sigma = 0.01
    q1, b1, p1, _, nis, reason = _update(q, b, p, z, ref, sigma, np.inf)
    h = rotation_matrix(q) @ ref
    hm = np.hstack([skew(h), np.zeros((3, 3))])
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x, kf.P = np.zeros(6), p.copy()
    kf.update(z - h, R=np.eye(3) * sigma**2, H=hm)  # filterpy: Joseph form
    assert np.allclose(p1, kf.P, rtol=1e-10, atol=1e-16)
    dx = kf.x
    assert np.allclose(b1, b + dx[3:], atol=1e-15)
    expected = Rotation.from_rotvec(-dx[:3]) * Rotation.from_quat(q)
    assert (Rotation.from_quat(q1) * expected.inv()).magnitude() < 1e-14
    assert nis == pytest.approx(float(kf.y @ kf.SI @ kf.y), rel=1e-10)
    assert reason == 0


def test_measurement_jacobian_matches_finite_differences():
    q, _, _, _ = _state(3)
    ref = np.array([0.1, 0.9, -0.2])
    h0 = rotation_matrix(q) @ ref
    jac = skew(h0)
    eps = 1e-7
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        qp = (Rotation.from_rotvec(-d) * Rotation.from_quat(q)).as_quat()
        assert np.allclose((rotation_matrix(qp) @ ref - h0) / eps, jac[:, j], atol=1e-6)


def test_gate_rejects_an_outlier_and_records_the_reason():
    n = 200
    t = np.arange(n, dtype=np.int64) * 10**8
    truth = Rotation.identity()
    acc = np.tile([0.0, 0.0, 1.0], (n, 1))
    acc[100] = [1.0, 0.0, 0.0]  # a 90° outlier
    rec = run_mekf(
        t,
        np.zeros((n, 3)),
        [VectorMeasurements('acc', np.array([0, 0, 1.0]), acc, 0.01)],
        truth.as_quat(),
    )
    assert rec.decision['acc'][100] == 1 and (rec.decision['acc'] == 0).sum() == n - 1
    assert rec.nis['acc'][100] > 100


def test_compiled_and_numpy_backends_agree():
    rng = np.random.default_rng(4)
    n = 500
    t = np.arange(n, dtype=np.int64) * 10**8
    gyro = rng.normal(size=(n, 3)) * 0.01
    vecs = [
        VectorMeasurements(
            'a', np.array([0, 0, 1.0]), rng.normal(size=(n, 3)) * 0.05 + [0, 0, 1], 0.05, 0.2
        ),
        VectorMeasurements(
            'm',
            np.array([0, 0.4, -0.9]),
            rng.normal(size=(n, 3)) * 0.05 + [0, 0.4, -0.9],
            0.05,
            heading_only=True,
        ),
    ]
    a = run_mekf(t, gyro, vecs, np.array([0, 0, 0, 1.0]), backend='numpy')
    b = run_mekf(t, gyro, vecs, np.array([0, 0, 0, 1.0]))
    assert np.allclose(a.q, b.q, atol=1e-13) and np.allclose(a.p, b.p, atol=1e-15)
    assert all(np.array_equal(a.decision[k], b.decision[k]) for k in a.decision)
    sa, sb = rts_smooth(a, backend='numpy'), rts_smooth(b)
    assert np.allclose(sa.q, sb.q, atol=1e-13) and np.allclose(sa.p, sb.p, atol=1e-15)


def test_record_as_streams():
    n = 50
    t = np.arange(n, dtype=np.int64) * 10**8
    acc = np.tile([0.0, 0.0, 1.0], (n, 1))
    acc[10] = np.nan  # no reading
    rec = run_mekf(
        t,
        np.zeros((n, 3)),
        [VectorMeasurements('acc', np.array([0, 0, 1.0]), acc, 0.01)],
        np.array([0, 0, 0, 1.0]),
    )
    streams = rec.streams()
    state = streams['/filter/state']
    assert state.columns['attitude_3sigma'].shape == (n, 3) and state.units['gyro_bias'] == 'rad/s'
    inn = streams['/filter/innovation/acc']
    assert inn.columns['decision'][10] == -1 and np.isnan(inn.columns['nis'][10])
    assert np.all(inn.columns['decision'][np.arange(n) != 10] == 0)


def test_calibration_transition_matches_a_gyro_model_propagated_with_scipy():
    """Φ's columns for δb, δs, δm against the attitude a perturbed gyro model really reaches."""
    from reconstruct.gyro_calibration import GyroParameters

    rng = np.random.default_rng(8)
    layout = GyroParameters(scale_factor=True, misalignment=True)
    c = np.concatenate(
        [rng.normal(size=3) * 1e-4, rng.normal(size=3) * 2e-3, rng.normal(size=6) * 1e-3]
    )
    s = FilterSettings(scale_factor=True, misalignment=True)
    q = Rotation.random(random_state=8).as_quat()
    w_meas, dt, eps = np.array([0.05, -0.08, 0.03]), 0.1, 1e-6
    p = s.initial_covariance()
    q1, _, _, phi = _propagate(q, c, p, w_meas, dt, s)
    assert phi.shape == (15, 15)

    def turned(cc):
        # the body rate this gyro model implies, held over dt, applied with scipy
        w = np.linalg.solve(layout.matrix(cc), w_meas - cc[:3])
        return Rotation.from_rotvec(-w * dt) * Rotation.from_quat(q)

    for j in range(12):
        d = np.zeros(12)
        d[j] = eps
        # c_true = ĉ + δc: the attitude error it makes, R_true = (I − [δθ]×) R̂
        dtheta = -(turned(c + d) * Rotation.from_quat(q1).inv()).as_rotvec()
        assert np.allclose(dtheta / eps, phi[:3, 3 + j], atol=2e-6), j  # Φ: 2nd order in ω dt
    # the calibration states are constants
    assert np.array_equal(phi[3:, 3:], np.eye(12))


def test_compiled_and_numpy_agree_with_gyro_calibration():
    rng = np.random.default_rng(9)
    n = 400
    t = np.arange(n, dtype=np.int64) * 10**8
    gyro = rng.normal(size=(n, 3)) * 0.05 + [0.1, -0.05, 0.08]
    vecs = [
        VectorMeasurements(
            'a', np.array([0, 0, 1.0]), rng.normal(size=(n, 3)) * 0.01 + [0, 0, 1], 0.01
        ),
        VectorMeasurements(
            'm', np.array([0, 0.6, -0.8]), rng.normal(size=(n, 3)) * 0.01 + [0, 0.6, -0.8], 0.01
        ),
    ]
    s = FilterSettings(scale_factor=True, misalignment=True)
    a = run_mekf(t, gyro, vecs, np.array([0, 0, 0, 1.0]), settings=s, backend='numpy')
    b = run_mekf(t, gyro, vecs, np.array([0, 0, 0, 1.0]), settings=s)
    assert b.p.shape == (n, 15, 15) and b.calibration.shape == (n, 9)
    assert np.allclose(a.q, b.q, atol=1e-12) and np.allclose(a.p, b.p, atol=1e-14)
    assert np.allclose(a.calibration, b.calibration, atol=1e-12)
    sa, sb = rts_smooth(a, backend='numpy'), rts_smooth(b)
    assert np.allclose(sa.q, sb.q, atol=1e-12) and np.allclose(
        sa.calibration, sb.calibration, atol=1e-12
    )
