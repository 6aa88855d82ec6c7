"""A simulated LEO pass with known truth: Earth pointing with a yaw wobble, a Sun sensor (no
readings in eclipse), a magnetometer (tilted-dipole field, known to the filter), gyros with a
bias and white noise. The filter must be consistent: NEES within the 95 % χ² bounds, the
attitude error inside the 3σ envelope at least 99 % of the time, the bias converged within 3σ.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from reconstruct.attitude_filter import FilterSettings, VectorMeasurements, run_mekf
from reconstruct.attitude_smoother import rts_smooth
from sensors.ephemerides import sun_position_gcrf
from sensors.frames import lvlh_ccsds_from_gcrf
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import in_eclipse
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-03-20T00:00:00')
GYRO_NOISE, BIAS_WALK = 2e-4, 1e-6  # rad/√s, rad/s/√s
SUN_SIGMA, MAG_SIGMA = 2e-3, 5e-3  # unit-vector component noise (≈ rad)
BIAS = np.array([3e-4, -2e-4, 1.5e-4])  # rad/s


def _dipole_gcrf(r):
    m = np.array([0.05, -0.1, -1.0])
    m /= np.linalg.norm(m)
    rn = np.linalg.norm(r, axis=1, keepdims=True)
    u = r / rn
    return 3 * np.sum(m * u, axis=1, keepdims=True) * u - m


@pytest.fixture(scope='module')
def simulated():
    rng = np.random.default_rng(7)
    n, dt = 60_000, 0.1  # 100 min at 10 Hz
    t = T0 + np.arange(n, dtype=np.int64) * 10**8
    orbit = KeplerJ2Orbit.from_elements(T0, 6_978e3, 0.001, np.radians(97.8), 0.0, 0.0, 0.0)
    scene = Scene.from_orbit(orbit, t)
    yaw = np.radians(2.0) * np.sin(2 * np.pi * (t - T0) * 1e-9 / 300.0)
    truth = Rotation.from_rotvec(np.outer(yaw, [0, 0, 1.0])) * lvlh_ccsds_from_gcrf(
        scene.r_gcrf, scene.v_gcrf
    )
    # gyro: the true body rate over each step (from the attitude history), plus bias and noise
    rel = truth[1:] * truth[:-1].inv()
    rate = np.vstack([-rel.as_rotvec() / dt, np.zeros((1, 3))])
    bias_path = BIAS + np.cumsum(rng.normal(size=(n, 3)) * BIAS_WALK * np.sqrt(dt), axis=0)
    gyro = rate + bias_path + rng.normal(size=(n, 3)) * GYRO_NOISE / np.sqrt(dt)
    sun = sun_position_gcrf(t) - scene.r_gcrf
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    sun_body = truth.apply(sun) + rng.normal(size=(n, 3)) * SUN_SIGMA
    eclipse = in_eclipse(scene)
    sun_body[eclipse] = np.nan
    mag = _dipole_gcrf(scene.r_gcrf)
    mag /= np.linalg.norm(mag, axis=1, keepdims=True)
    mag_body = truth.apply(mag) + rng.normal(size=(n, 3)) * MAG_SIGMA
    meas = [
        VectorMeasurements('sun', sun, sun_body, SUN_SIGMA),
        VectorMeasurements('magnetometer', mag, mag_body, MAG_SIGMA),
    ]
    q0 = (Rotation.from_rotvec([0.02, -0.01, 0.03]) * truth[0]).as_quat()
    settings = FilterSettings(
        gyro_noise=GYRO_NOISE,
        bias_walk=BIAS_WALK,
        initial_attitude_sigma=0.05,
        initial_bias_sigma=2e-3,
    )
    rec = run_mekf(t, gyro, meas, q0, settings=settings)
    return truth, bias_path, rec, eclipse


def _errors(truth, bias_path, q, b):
    dtheta = -(truth * Rotation.from_quat(q).inv()).as_rotvec()  # R_true = (I − [δθ]×) R
    return np.concatenate([dtheta, bias_path - b], axis=1)


def test_the_pass_has_an_eclipse(simulated):
    _, _, _, eclipse = simulated
    assert 0.2 < eclipse.mean() < 0.5


def test_filter_is_consistent(simulated, capsys):
    truth, bias_path, rec, _ = simulated
    err = _errors(truth, bias_path, rec.q, rec.bias)
    settle = 6000  # the first 10 min: the bias is being learnt
    nees = np.einsum('ki,kij,kj->k', err, np.linalg.inv(rec.p), err)[settle:]
    lo, hi = chi2.ppf([0.025, 0.975], 6)
    inside = np.abs(err[settle:, :3]) <= 3 * rec.attitude_sigma[settle:]
    with capsys.disabled():
        print(
            f'\nsimulated LEO pass: mean NEES {nees.mean():.2f} (6 dof; 95 % bounds {lo:.2f}–{hi:.2f}), {100 * np.mean(inside.all(axis=1)):.2f} % of epochs inside 3σ, final bias error {np.round((bias_path[-1] - rec.bias[-1]) * 1e6, 2).tolist()} µrad/s (3σ {np.round(3 * rec.bias_sigma[-1] * 1e6, 2).tolist()})'
        )
    assert lo < nees.mean() < hi
    assert np.mean((nees > lo) & (nees < hi)) > 0.9
    assert np.mean(inside.all(axis=1)) >= 0.99
    assert np.all(np.abs(bias_path[-1] - rec.bias[-1]) <= 3 * rec.bias_sigma[-1])


def test_smoother_is_consistent_and_better(simulated):
    truth, bias_path, rec, eclipse = simulated
    smooth = rts_smooth(rec)
    err_f = _errors(truth, bias_path, rec.q, rec.bias)
    err_s = _errors(truth, bias_path, smooth.q, smooth.bias)
    inside = np.abs(err_s[:, :3]) <= 3 * smooth.attitude_sigma
    assert np.mean(inside.all(axis=1)) >= 0.99
    # In sunlight (two vector sensors) the smoother's error is smaller; through the eclipse the
    # error about the field line is one random-walk realization, so only its envelope is
    # compared: the smoothed one is tighter everywhere.
    sunlit = ~eclipse
    sunlit[:6000] = False
    assert np.sqrt(np.mean(err_s[sunlit, :3] ** 2)) < np.sqrt(np.mean(err_f[sunlit, :3] ** 2))
    assert np.all(smooth.attitude_sigma[6000:] <= rec.attitude_sigma[6000:] + 1e-12)
