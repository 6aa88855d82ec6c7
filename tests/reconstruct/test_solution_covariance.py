"""The three-setpoint solutions' covariance against Monte Carlo runs of the resolver.

A two-axis sun sensor and a dihedral of the Earth about the sun sensor's boresight fix the
attitude; 300 epochs, each resolved from readings with independent noise, give the sample
covariance the first-order formula must match, and normalized errors of mean 3.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reconstruct.pass_resolution import resolve_pass
from reconstruct.solution_covariance import geometric_jacobian, solution_covariance
from sensors.dihedral import DihedralSensor
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import EarthTarget, SunTarget
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-03-20T00:00:00')
SIGMAS = np.array([1e-3, 1e-3, 2e-3])  # rad: the sun angles, the Earth angle


@pytest.fixture(scope='module')
def geometry():
    orbit = KeplerJ2Orbit.from_elements(
        T0, 6_978e3, 0.001, np.radians(97.8), 0.0, 0.0, np.radians(90.0)
    )  # the Sun about 90° from nadir
    n = 300
    scene = Scene.from_orbit(orbit, T0 + np.arange(n, dtype=np.int64) * 10**9)
    z = np.array([0.0, 0.0, 1.0])
    sensors = [
        DihedralSensor('sun_a', sensitive=np.array([1.0, 0, 0]), zero_reference=z,
                       target=SunTarget(), precision=SIGMAS[0]),
        DihedralSensor('sun_b', sensitive=np.array([0, 1.0, 0]), zero_reference=z,
                       target=SunTarget(), precision=SIGMAS[1]),
        DihedralSensor('earth', sensitive=z, zero_reference=np.array([1.0, 0, 0]),
                       target=EarthTarget(), precision=SIGMAS[2]),
    ]  # fmt: skip
    sun = SunTarget().direction_gcrf(scene)[0]
    nadir = -scene.r_gcrf[0] / np.linalg.norm(scene.r_gcrf[0])
    align, _ = Rotation.align_vectors(
        [[0.2, -0.1, 1.0], [1.0, 0.3, 0.0]], [sun, nadir], weights=[np.inf, 1.0]
    )
    truth = Rotation.from_quat(np.tile(align.as_quat(), (n, 1)))  # inertial, for 5 minutes
    return scene, sensors, truth


def test_the_jacobian_is_the_sensor_model_moved(geometry):
    scene, sensors, truth = geometry
    jac = geometric_jacobian(sensors[0], scene, truth)
    # about the sensitive axis x, the sun's dihedral angle turns one for one, the other way
    # (R_true = (I − [δθ]×) R̂ turns the frame by −δθ)
    assert np.allclose(jac[:, 0], -1.0, atol=0.05)
    moved = sensors[0].measure(scene, Rotation.from_rotvec([-1e-4, 0.0, 0.0]) * truth)
    assert np.allclose(moved - sensors[0].measure(scene, truth), jac[:, 0] * 1e-4, atol=1e-9)


def test_monte_carlo_errors_match_the_covariance(geometry, capsys):
    scene, sensors, truth = geometry
    values = np.column_stack([s.measure(scene, truth) for s in sensors])
    rng = np.random.default_rng(1)
    series = resolve_pass(
        sensors, values + rng.normal(size=values.shape) * SIGMAS, scene, initial=truth[0]
    )
    assert np.all(series.solved)
    cov = solution_covariance(sensors, scene, series.body_from_gcrf_xyzw)
    err = -(truth * Rotation.from_quat(series.body_from_gcrf_xyzw).inv()).as_rotvec()
    nees = np.einsum('ni,nij,nj->n', err, np.linalg.inv(cov), err)
    sample = np.sqrt(np.diag(np.cov(err.T)))
    formula = np.sqrt(np.diag(cov.mean(axis=0)))
    with capsys.disabled():
        print(
            f'\nthree-setpoint covariance: Monte Carlo 1σ {np.round(np.degrees(sample), 4).tolist()}°'
            f', formula {np.round(np.degrees(formula), 4).tolist()}°, mean NEES {nees.mean():.2f}'
        )
    assert 3 - 0.6 < nees.mean() < 3 + 0.6  # 95 % bounds of a mean of 300: ±0.28
    assert np.allclose(sample, formula, rtol=0.15)


def test_dependent_setpoints_have_no_covariance(geometry):
    scene, sensors, truth = geometry
    same = [sensors[0], sensors[0], sensors[2]]
    cov = solution_covariance(same, scene, truth.as_quat())
    assert np.all(np.isnan(cov))


def test_solutions_fed_to_the_filter_as_quaternions_with_their_covariance(geometry, capsys):
    """Gyro + the solutions: the filter is consistent and better than the solutions alone."""
    from reconstruct.attitude_filter import FilterSettings, run_mekf
    from reconstruct.attitude_smoother import rts_smooth
    from reconstruct.solution_covariance import as_filter_measurements

    scene, sensors, truth = geometry
    rng = np.random.default_rng(2)
    values = np.column_stack([s.measure(scene, truth) for s in sensors])
    series = resolve_pass(
        sensors, values + rng.normal(size=values.shape) * SIGMAS, scene, initial=truth[0]
    )
    cov = solution_covariance(sensors, scene, series.body_from_gcrf_xyzw)
    # a 10 Hz gyro (inertial attitude: zero rate, a bias) and the 1 Hz solutions on its grid
    t = scene.t_ns[0] + np.arange(10 * (len(scene) - 1) + 1, dtype=np.int64) * 10**8
    gyro = 2e-5 + rng.normal(size=(t.size, 3)) * 1e-5 / np.sqrt(0.1)
    meas = as_filter_measurements(series, cov, t)
    s = FilterSettings(gyro_noise=1e-5, bias_walk=1e-8, initial_attitude_sigma=0.01,
                       initial_bias_sigma=1e-4)  # fmt: skip
    rec = run_mekf(t, gyro, [meas], series.body_from_gcrf_xyzw[0], settings=s)
    sm = rts_smooth(rec)
    true_q = truth[0]
    e = -(true_q * Rotation.from_quat(sm.q).inv()).as_rotvec()
    nees = np.einsum('ni,nij,nj->n', e, np.linalg.inv(sm.p[:, :3, :3]), e)
    e_sol = -(truth * Rotation.from_quat(series.body_from_gcrf_xyzw).inv()).as_rotvec()
    rms, rms_sol = (np.degrees(np.sqrt(np.mean(np.sum(x**2, axis=1)))) for x in (e, e_sol))
    accepted = np.mean(rec.decision['three_setpoint'][rec.decision['three_setpoint'] >= 0] == 0)
    with capsys.disabled():
        print(
            f"\nsolutions fed to the filter: smoothed RMS {rms:.4f}° against the solutions' "
            f'{rms_sol:.4f}°, mean NEES {nees.mean():.2f}, {accepted * 100:.1f} % accepted'
        )
    assert accepted > 0.99
    assert rms < rms_sol / 5
    assert np.mean(nees <= 14.16) > 0.99


def test_the_compiled_recursion_is_its_numpy_reference():
    """A mixed law's carried covariance: the numba kernel against the plain loop, 1e-12 relative."""
    from reconstruct.pass_resolution import resolve_pass
    from tests.reconstruct.test_chain_shortcut import _earth, _gyro, _pass

    scene, truth, omega = _pass(300)
    sensors = [_earth('roll', [1, 0, 0]), _earth('pitch', [0, 1, 0]), _gyro('yaw', [0, 0, 1])]
    values = np.column_stack(
        [
            s.measure_rate(omega) if k == 2 else s.measure(scene, truth)
            for k, s in enumerate(sensors)
        ]
    )
    series = resolve_pass(sensors, values, scene, initial=truth[0], initial_omega_body=omega[0])
    kw = {'initial_covariance': np.eye(3) * 1e-8, 'bias_variance': np.array([0.0, 0.0, 1e-10])}
    compiled = solution_covariance(sensors, scene, series.body_from_gcrf_xyzw, **kw)
    reference = solution_covariance(
        sensors, scene, series.body_from_gcrf_xyzw, **kw, backend='numpy'
    )
    assert np.isfinite(compiled).all()
    np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-24)
    assert compiled[-1, 2, 2] > 5 * compiled[0, 2, 2]  # the yaw's random walk and bias drift
