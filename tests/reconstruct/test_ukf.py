"""The unscented variant (filterpy's UnscentedKalmanFilter, error-state sigma points) against
the MEKF and the truth on a short simulated pass."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import FilterSettings, VectorMeasurements, run_mekf
from reconstruct.attitude_ukf import run_ukf


def test_ukf_agrees_with_the_mekf_and_is_consistent():
    rng = np.random.default_rng(0)
    n, dt = 800, 0.1
    t = np.arange(n, dtype=np.int64) * 10**8
    truth = Rotation.from_rotvec(np.outer(np.arange(n) * dt, [1e-2, -5e-3, 1.1e-2]))
    rate = np.vstack([-(truth[1:] * truth[:-1].inv()).as_rotvec() / dt, np.zeros((1, 3))])
    bias = np.array([2e-4, -1e-4, 3e-4])
    gyro = rate + bias + rng.normal(size=(n, 3)) * 2e-4 / np.sqrt(dt)
    r1, r2 = np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8])
    meas = [
        VectorMeasurements('sun', r1, truth.apply(r1) + rng.normal(size=(n, 3)) * 2e-3, 2e-3),
        VectorMeasurements('mag', r2, truth.apply(r2) + rng.normal(size=(n, 3)) * 5e-3, 5e-3),
    ]
    settings = FilterSettings(
        gyro_noise=2e-4, bias_walk=1e-6, initial_attitude_sigma=0.05, initial_bias_sigma=2e-3
    )
    q0 = (Rotation.from_rotvec([0.02, -0.01, 0.03]) * truth[0]).as_quat()
    rec = run_mekf(t, gyro, meas, q0, settings=settings)
    q, b, p = run_ukf(t, gyro, meas, q0, settings=settings)
    # the two filters see the same information: their estimates differ far less than their σ
    diff = (Rotation.from_quat(q) * Rotation.from_quat(rec.q).inv()).magnitude()
    assert np.max(diff[200:]) < 0.2 * np.min(
        np.sqrt(np.trace(rec.p[200:, :3, :3], axis1=1, axis2=2))
    )
    err = -(truth * Rotation.from_quat(q).inv()).as_rotvec()
    full = np.concatenate([err, bias - b], axis=1)
    nees = np.einsum('ki,kij,kj->k', full, np.linalg.inv(p), full)[200:]
    assert 1.24 < nees.mean() < 14.45  # the 95 % χ² bounds for 6 degrees of freedom
