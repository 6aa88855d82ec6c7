"""In-flight gyro calibration on a simulated pass of slews seen by a star tracker.

The gyro has scale-factor errors of a few 1e-3 and misalignments of about a milliradian
(``reconstruct.gyro_calibration``'s model); the spacecraft slews at 1°/s about each axis in
turn. The filter estimating the twelve gyro parameters must find them within its 3σ and stay
consistent; the filter estimating the bias alone cannot.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import FilterSettings, QuaternionMeasurements, run_mekf
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.gyro_calibration import MISALIGNMENT_PAIRS, GyroParameters

N, DT = 12_000, 0.1  # 20 min at 10 Hz
BIAS = np.array([2e-5, -1e-5, 1.5e-5])
SCALE = np.array([3e-3, -2e-3, 1.5e-3])
MISALIGNMENT = np.array([0.8e-3, -0.5e-3, 0.3e-3, 1.0e-3, -0.7e-3, 0.4e-3])
STAR_COV = np.diag([2e-5, 2e-5, 1.6e-4]) ** 2  # boresight +z
SETTINGS = dict(
    gyro_noise=1e-5, bias_walk=1e-8, initial_attitude_sigma=1e-3, initial_bias_sigma=1e-4,
    initial_scale_sigma=5e-3, initial_misalignment_sigma=3e-3,
)  # fmt: skip


@pytest.fixture(scope='module')
def slews():
    rng = np.random.default_rng(21)
    t = np.arange(N, dtype=np.int64) * 10**8
    # 1°/s about x, y, z, −x, −y, −z, 60 s each, with 20 s pauses, over and over
    phase = (np.arange(N) * DT) % 480.0
    axis = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    slot = (phase // 80).astype(int)
    moving = (phase % 80) < 60
    rate = np.radians(1.0) * axis[slot] * moving[:, None] + [2e-4, -1e-4, 1e-4]
    steps = Rotation.from_rotvec(-rate[:-1] * DT)
    att = [Rotation.from_euler('xyz', [0.3, 0.1, -0.4])]
    for r in steps:  # body_{k+1} = exp(−ω dt) body_k, exact for a rate held over the step
        att.append(r * att[-1])
    truth = Rotation.concatenate(att)
    true_c = np.concatenate([BIAS, SCALE, MISALIGNMENT])
    model = GyroParameters(True, True).matrix(true_c)
    gyro = rate @ model.T + BIAS + rng.normal(size=(N, 3)) * SETTINGS['gyro_noise'] / np.sqrt(DT)
    star = (
        Rotation.from_rotvec(rng.multivariate_normal(np.zeros(3), STAR_COV, N)) * truth
    ).as_quat()
    star[np.arange(N) % 5 != 0] = np.nan  # 2 Hz
    return t, gyro, truth, star, true_c


def _nees(truth, q, p):
    e = -(truth * Rotation.from_quat(q).inv()).as_rotvec()
    return np.einsum('ni,nij,nj->n', e, np.linalg.inv(p[:, :3, :3]), e)


def test_scale_factors_and_misalignments_are_found_within_3_sigma(slews, capsys):
    t, gyro, truth, star, true_c = slews
    meas = [QuaternionMeasurements('star', star, STAR_COV)]
    s = FilterSettings(**SETTINGS, scale_factor=True, misalignment=True)
    rec = run_mekf(t, gyro, meas, truth[0].as_quat(), settings=s)
    smooth = rts_smooth(rec)
    est = np.concatenate([rec.bias[-1], rec.calibration[-1]])
    sigma = np.sqrt(np.diag(rec.p[-1])[3:])
    z = (est - true_c) / sigma
    names = ['bx', 'by', 'bz', 'sx', 'sy', 'sz'] + [
        f'm{"xyz"[i]}{"xyz"[j]}' for i, j in MISALIGNMENT_PAIRS
    ]
    after = slice(2400, None)
    nees = _nees(truth, rec.q, rec.p)[after]
    nees_s = _nees(truth, smooth.q, smooth.p)[after]
    # bias only, and no lock-out test (its recoveries would hide the model's inadequacy)
    plain = run_mekf(
        t, gyro, meas, truth[0].as_quat(), settings=FilterSettings(**SETTINGS, lockout_s=None)
    )
    nees_plain = _nees(truth, plain.q, plain.p)[after]
    with capsys.disabled():
        print('\ngyro calibration after 20 min of slews (estimate − truth, in σ):')
        print('  ' + ', '.join(f'{n} {v:+.2f}' for n, v in zip(names, z, strict=True)))
        print(
            f'  scale-factor 1σ {np.round(sigma[3:6] * 1e6, 1).tolist()} ppm, misalignment 1σ '
            f'{np.round(sigma[6:] * 1e6, 1).tolist()} µrad; mean NEES filter {nees.mean():.2f}, '
            f'smoother {nees_s.mean():.2f}; bias only: {nees_plain.mean():.1f}'
        )
    assert np.all(np.abs(z) < 3.0)
    assert np.all(sigma[3:6] < 1e-4) and np.all(sigma[6:] < 1e-4)  # 5e-3 and 3e-3 at the start
    assert 2.0 < nees.mean() < 4.5 and 1.5 < nees_s.mean() < 4.5
    assert nees_plain.mean() > 20.0  # the bias alone cannot explain the slews' errors
    assert np.allclose(smooth.calibration[0], smooth.calibration[-1], atol=3 * sigma[3:].max())


def test_the_batch_correction_is_the_single_one():
    rng = np.random.default_rng(3)
    layout = GyroParameters(True, True)
    c = rng.normal(size=(50, 12)) * 1e-3
    w = rng.normal(size=(50, 3)) * 0.1
    one = np.array([layout.correct(ci, wi) for ci, wi in zip(c, w, strict=True)])
    assert np.allclose(layout.correct_many(c, w), one, atol=1e-17)
    # against the model written out: ω_m = (I + S + M) ω + b
    assert np.allclose(
        np.einsum('nij,nj->ni', np.stack([layout.matrix(ci) for ci in c]), one) + c[:, :3],
        w,
        atol=1e-15,
    )
