"""The misalignment estimate against scipy's nonlinear least squares on the exact model
``b = exp([m]×) u`` (not linearized), on directions drawn here, and against the truth."""

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from reconstruct.sensor_misalignment import estimate_misalignment


def _readings(m_true, sigma, n=3000, seed=5):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    b = Rotation.from_rotvec(m_true).apply(u)
    b = Rotation.from_rotvec(rng.normal(0, sigma, (n, 3))).apply(b)
    return u, b


def test_against_nonlinear_least_squares_and_the_truth():
    m_true = np.radians([0.3, -0.8, 0.5])
    sigma = 2e-3
    u, b = _readings(m_true, sigma)
    est = estimate_misalignment('s', b, u, sigma, np.zeros((len(u), 3, 3)))

    def residual(m):
        return (Rotation.from_rotvec(m).apply(u) - b).ravel()

    exact = least_squares(residual, np.zeros(3), xtol=1e-15, ftol=1e-15).x
    # first order in m: the linearization error is ~|m|² ≈ 2e-4 rad of 1.7e-2
    assert np.all(np.abs(est.rotvec_rad - exact) < 0.02 * np.linalg.norm(m_true))
    assert np.all(
        np.abs(est.rotvec_rad - m_true) < 3 * est.sigma_rad + 0.02 * np.linalg.norm(m_true)
    )
    # its σ is the least-squares σ: σ / √(readings · 2/3) per axis for isotropic directions
    assert np.allclose(est.sigma_rad, sigma / np.sqrt(len(u) * 2 / 3), rtol=0.1)


def test_a_direction_fixed_in_body_leaves_its_own_axis_unseen():
    rng = np.random.default_rng(1)
    u = np.tile([0.0, 0.0, 1.0], (500, 1)) + rng.normal(0, 1e-3, (500, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    b = Rotation.from_rotvec(np.radians([0.2, 0.1, 0.0])).apply(u)
    est = estimate_misalignment('s', b, u, 1e-3, np.zeros((500, 3, 3)))
    assert est.sigma_rad[2] > 10 * max(est.sigma_rad[:2])


def test_epochs_not_anchored_or_uncertain_are_not_used():
    m_true = np.radians([0.0, 0.5, 0.0])
    u, b = _readings(m_true, 1e-3, n=200)
    cov = np.zeros((200, 3, 3))
    cov[:150] = np.eye(3) * (1e-3) ** 2  # the attitude no better than the sensor there
    est = estimate_misalignment('s', b, u, 1e-3, cov)
    assert est.readings == 50
    anchored = np.zeros(200, dtype=bool)
    anchored[150:160] = True
    assert estimate_misalignment('s', b, u, 1e-3, cov, anchored) is None  # 10 < 20 readings
