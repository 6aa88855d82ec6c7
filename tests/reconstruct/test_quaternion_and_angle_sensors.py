"""A pass with an anisotropic star tracker, a two-axis sun sensor read as angles and a
magnetometer, with known truth: the filter is consistent only with the tracker's full
covariance, the angles are as accurate as the same readings turned into a direction with an
honest covariance instead of an inflated one, and after a divergence
the filter recovers only by re-initializing.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from reconstruct.attitude_filter import (
    REASON_GATED,
    DihedralPairMeasurements,
    FilterSettings,
    QuaternionMeasurements,
    VectorMeasurements,
    run_mekf,
)
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.filter_measurements import pair_planes
from sensors.dihedral import DihedralSensor
from sensors.dihedral_pair import DihedralPair

N, DT = 6_000, 0.1  # 10 min at 10 Hz
GYRO_NOISE, BIAS_WALK = 1e-4, 1e-6
STAR_CROSS, STAR_ROLL = 2e-5, 2e-4  # rad, 1σ across and about the boresight
BORESIGHT = np.array([0.0, -0.6, 0.8])
SUN_SIGMA = 1e-3  # rad per angle
SETTINGS = FilterSettings(gyro_noise=GYRO_NOISE, bias_walk=BIAS_WALK, initial_bias_sigma=1e-3)


def _star_covariance():
    b = BORESIGHT / np.linalg.norm(BORESIGHT)
    return STAR_CROSS**2 * (np.eye(3) - np.outer(b, b)) + STAR_ROLL**2 * np.outer(b, b)


def _pair():
    mount = Rotation.from_euler('x', 40.0, degrees=True)
    z = np.array([0.0, 0.0, 1.0])
    return DihedralPair(
        DihedralSensor('a', mount, sensitive=np.array([1.0, 0, 0]), zero_reference=z),
        DihedralSensor('b', mount, sensitive=np.array([0, 1.0, 0]), zero_reference=z),
    )


@pytest.fixture(scope='module')
def simulated():
    rng = np.random.default_rng(11)
    t = np.arange(N, dtype=np.int64) * 10**8
    # a slow tumble with a wobble: every axis of rotation is exercised
    angle = np.column_stack(
        [0.3 * np.sin(t * 1e-9 / 40), 0.2 * np.cos(t * 1e-9 / 55), 1e-3 * t * 1e-9]
    )
    truth = Rotation.from_rotvec(angle) * Rotation.from_euler('xyz', [0.2, -0.4, 1.0])
    rel = truth[1:] * truth[:-1].inv()
    rate = np.vstack([-rel.as_rotvec() / DT, np.zeros((1, 3))])
    bias = np.array([2e-4, -1e-4, 1.5e-4])
    gyro = rate + bias + rng.normal(size=(N, 3)) * GYRO_NOISE / np.sqrt(DT)
    cov = _star_covariance()
    star = (Rotation.from_rotvec(rng.multivariate_normal(np.zeros(3), cov, N)) * truth).as_quat()
    star[np.arange(N) % 5 != 0] = np.nan  # 2 Hz
    pair = _pair()
    sun = np.array([0.3, 0.5, 0.8])
    sun /= np.linalg.norm(sun)
    u = truth.apply(sun)
    planes = pair_planes(pair)
    angles = np.column_stack(
        [np.arctan2(u @ planes[1], u @ planes[0]), np.arctan2(u @ planes[3], u @ planes[2])]
    )
    angles += rng.normal(size=angles.shape) * SUN_SIGMA
    bore = pair.first.mounting.apply([0.0, 0.0, 1.0])
    angles[u @ bore < np.cos(np.radians(60.0))] = np.nan
    mag = np.array([0.6, -0.7, 0.2])
    mag /= np.linalg.norm(mag)
    mag_body = truth.apply(mag) + rng.normal(size=(N, 3)) * 5e-3
    return t, gyro, truth, star, pair, sun, angles, mag, mag_body


def _nees(truth, rec):
    e = -(truth * Rotation.from_quat(rec.q).inv()).as_rotvec()
    p = rec.p[:, :3, :3]
    return np.einsum('ni,nij,nj->n', e, np.linalg.inv(p), e), np.degrees(np.linalg.norm(e, axis=1))


def test_full_star_tracker_covariance_is_consistent_and_an_isotropic_one_is_not(simulated):
    t, gyro, truth, star, *_ = simulated
    q0 = (Rotation.from_rotvec([0.01, -0.01, 0.01]) * truth[0]).as_quat()
    full = run_mekf(t, gyro, [QuaternionMeasurements('star', star, _star_covariance())], q0,
                    settings=SETTINGS)  # fmt: skip
    # the usual shortcut: the cross-boresight σ on every axis
    iso = run_mekf(t, gyro, [QuaternionMeasurements('star', star, np.eye(3) * STAR_CROSS**2)],
                   q0, settings=SETTINGS)  # fmt: skip
    after = slice(600, None)  # after a minute of convergence
    nees_full, _ = _nees(truth, full)
    nees_iso, _ = _nees(truth, iso)
    m = nees_full[after].size
    lo, hi = chi2.ppf([0.025, 0.975], 3 * m) / m  # the 95 % bounds of the mean of m NEES
    inside = np.mean(nees_full[after] <= chi2.ppf(0.9973, 3)) * 100
    gated = np.mean(iso.decision['star'][iso.decision['star'] >= 0] == REASON_GATED) * 100
    print(
        f'\nstar tracker {STAR_CROSS:.0e}/{STAR_ROLL:.0e} rad: mean NEES full covariance '
        f'{nees_full[after].mean():.2f} (per-epoch chi2 mean 3), isotropic '
        f'{nees_iso[after].mean():.1f}; {inside:.2f} % inside the 3σ ellipsoid; isotropic gated '
        f'{gated:.1f} % of readings'
    )
    # mean NEES of correlated epochs: looser than the i.i.d. bounds, still far from the shortcut
    assert 2.4 < nees_full[after].mean() < 3.6, (lo, hi)
    assert inside > 99.0
    assert nees_iso[after].mean() > 10.0  # overconfident about the boresight


def test_angles_are_as_accurate_as_a_direction_and_honest_about_it(simulated):
    t, gyro, truth, _, pair, sun, angles, mag, mag_body = simulated
    q0 = (Rotation.from_rotvec([0.01, -0.01, 0.01]) * truth[0]).as_quat()
    magm = VectorMeasurements('mag', mag, mag_body, 5e-3)
    direct = run_mekf(
        t, gyro, [magm, DihedralPairMeasurements('sun', pair, sun, angles, SUN_SIGMA)], q0,
        settings=SETTINGS,
    )  # fmt: skip
    # the same readings as a direction with the conservative σ (largest sensitivity met)
    body = pair.direction_body(angles)
    sens = np.nanmax(pair.sensitivity(angles))
    as_vector = run_mekf(
        t, gyro, [magm, VectorMeasurements('sun', sun, body, SUN_SIGMA * sens)], q0,
        settings=SETTINGS,
    )  # fmt: skip
    after = slice(600, None)
    nees, err = _nees(truth, direct)
    nees_vec, err_vec = _nees(truth, as_vector)
    seen = np.isfinite(angles[:, 0])
    rms, rms_vec = np.sqrt(np.mean(err[after] ** 2)), np.sqrt(np.mean(err_vec[after] ** 2))
    sig = np.sqrt(np.trace(direct.p[after, :3, :3], axis1=1, axis2=2)).mean()
    sig_vec = np.sqrt(np.trace(as_vector.p[after, :3, :3], axis1=1, axis2=2)).mean()
    print(
        f'\nsun sensor angles: RMS {rms:.4f}°, mean NEES {nees[after].mean():.2f}, mean σ '
        f'{np.degrees(sig):.4f}°; as a direction with σ×{sens:.2f}: RMS {rms_vec:.4f}°, mean '
        f'NEES {nees_vec[after].mean():.2f}, mean σ {np.degrees(sig_vec):.4f}°; sun seen '
        f'{seen.mean() * 100:.0f} %'
    )
    assert 0.3 < seen.mean() < 0.95  # the sensor's field is crossed: gaps in the angles
    assert 2.5 < nees[after].mean() < 3.5
    assert abs(rms / rms_vec - 1) < 0.05
    # the direction's inflated σ makes its covariance pessimistic; the angles' is not
    assert nees_vec[after].mean() < nees[after].mean() and sig < sig_vec


def test_a_diverged_filter_recovers_by_reinitializing(simulated):
    t, gyro, truth, star, *_ = simulated
    star = star.copy()
    gyro = gyro.copy()
    star[2000:2400] = np.nan  # a 40 s outage...
    gyro[2000:2400, 2] += 0.02  # ...while the gyro is off by 0.02 rad/s: 46° unseen
    q0 = truth[0].as_quat()
    meas = [QuaternionMeasurements('star', star, _star_covariance())]
    # neither re-initialization nor the lock-out test: the gate keeps the filter off for good
    stuck = run_mekf(t, gyro, meas, q0, settings=replace(SETTINGS, lockout_s=None))
    s = FilterSettings(
        gyro_noise=GYRO_NOISE,
        bias_walk=BIAS_WALK,
        initial_bias_sigma=1e-3,
        reinit_after_s=20.0,
        lockout_s=None,
    )
    recovered = run_mekf(t, gyro, meas, q0, settings=s)
    _, err_stuck = _nees(truth, stuck)
    nees, err = _nees(truth, recovered)
    later = slice(2500, None)
    dec = stuck.decision['star'][2400:]
    print(
        f'\nafter a 40 s outage with a 46° gyro error: without re-initialization '
        f'{np.median(err_stuck[later]):.1f}° off ({np.mean(dec[dec >= 0] == REASON_GATED) * 100:.0f} % '
        f'of readings gated); re-initialized at {recovered.t_ns[recovered.reinitialized] * 1e-9} s, '
        f'then {np.sqrt(np.mean(err[later] ** 2)) * 3600:.1f}″ RMS'
    )
    assert np.median(err_stuck[later]) > 10.0
    assert recovered.reinitialized.tolist() == [2400]
    assert np.mean(nees[later] <= chi2.ppf(0.9973, 3)) > 0.99
    # the smoother crosses the gap: the gyro error is found as bias, the gap's attitude with it
    smoothed = rts_smooth(recovered)
    nees_s, err_s = _nees(truth, smoothed)
    gap = slice(2000, 2400)
    print(
        f'smoothed across the outage: worst {err_s[gap].max():.3f}°, '
        f'{np.mean(nees_s <= chi2.ppf(0.9973, 3)) * 100:.2f} % of the pass inside 3σ'
    )
    assert err_s[gap].max() < 2.0  # of the 46° the filter had drifted
    assert np.mean(nees_s <= chi2.ppf(0.9973, 3)) > 0.99


def test_the_unscented_filter_takes_the_same_measurements(simulated):
    from reconstruct.attitude_ukf import run_ukf

    t, gyro, truth, star, pair, sun, angles, mag, mag_body = simulated
    k = 1500  # the UKF runs in Python: 150 s of the pass
    meas = [
        VectorMeasurements('mag', mag, mag_body[:k], 5e-3),
        DihedralPairMeasurements('sun', pair, sun, angles[:k], SUN_SIGMA),
        QuaternionMeasurements('star', star[:k], _star_covariance()),
    ]
    q0 = (Rotation.from_rotvec([0.01, -0.01, 0.01]) * truth[0]).as_quat()
    q, _, p = run_ukf(t[:k], gyro[:k], meas, q0, settings=SETTINGS)
    rec = run_mekf(t[:k], gyro[:k], meas, q0, settings=SETTINGS)
    e_ukf = -(truth[:k] * Rotation.from_quat(q).inv()).as_rotvec()
    nees = np.einsum('ni,nij,nj->n', e_ukf, np.linalg.inv(p[:, :3, :3]), e_ukf)
    _, err = _nees(truth[:k], rec)
    after = slice(300, None)
    rms_ukf = np.degrees(np.sqrt(np.mean(np.sum(e_ukf[after] ** 2, axis=1))))
    rms_mekf = np.sqrt(np.mean(err[after] ** 2))
    print(
        f'\nUKF {rms_ukf * 3600:.1f}″ RMS (mean NEES {nees[after].mean():.2f}), MEKF {rms_mekf * 3600:.1f}″'
    )
    assert abs(rms_ukf / rms_mekf - 1) < 0.1
    assert 2.0 < nees[after].mean() < 4.5
