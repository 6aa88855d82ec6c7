"""Real data: BROAD trial 02, gyro + accelerometer (up) + magnetometer (magnetic north) in the
trial's ENU frame, against the optical truth, with BROAD's error measure (no heading offset
removed; RMS over the `movement` samples, NaN truth rows excluded)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from reconstruct.attitude_filter import FilterSettings, VectorMeasurements, run_mekf
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.error_metrics import heading_inclination_errors
from reconstruct.wahba import triad
from tests.conftest import DATA

BROAD = DATA / 'imu-ground-truth-broad'
#: Noise model (gyro 3e-4 rad/√s, bias walk 1e-4 rad/s/√s, accelerometer 0.02, magnetometer
#: 0.4 heading-only, 20 % norm gate on the accelerometer): chosen on a coarse grid on this
#: trial, the same for the filter and the smoother.
SETTINGS = FilterSettings(
    gyro_noise=3e-4, bias_walk=1e-4, initial_attitude_sigma=0.05, initial_bias_sigma=0.01
)
_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@pytest.fixture(scope='module')
def trial():
    with h5py.File(BROAD / '02_undisturbed_slow_rotation_B.hdf5') as f:
        data = {k: f[k][:] for k in ('imu_gyr', 'imu_acc', 'imu_mag', 'opt_quat', 'movement')}
        data['rate'] = float(f.attrs['sampling_rate'])
    return data


def _run(trial):
    fs = trial['rate']
    gyr, acc, mag = trial['imu_gyr'], trial['imu_acc'], trial['imu_mag']
    t = (np.arange(len(gyr)) / fs * 1e9).astype(np.int64)
    a = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    m = mag / np.linalg.norm(mag, axis=1, keepdims=True)
    # magnetic north in ENU, its dip from the first 5 s of data (not from the truth)
    first = int(5 * fs)
    dip = np.arccos(np.median(np.sum(a[:first] * m[:first], axis=1))) - np.pi / 2
    north = np.array([0.0, np.cos(dip), -np.sin(dip)])
    q0 = triad(a[:1], m[:1], np.array([[0, 0, 1.0]]), north[None]).as_quat().reshape(4)
    meas = [
        VectorMeasurements(
            'accelerometer', np.array([0, 0, 1.0]), acc, 0.02, disturbance_threshold=0.2
        ),
        VectorMeasurements('magnetometer', north, mag, 0.4, heading_only=True),
    ]
    rec = run_mekf(t, gyr, meas, q0, settings=SETTINGS)
    return rec, rts_smooth(rec)


def test_broad_trial_02(trial, capsys):
    rec, smooth = _run(trial)
    truth = trial['opt_quat'][:, [1, 2, 3, 0]]  # ENU_from_sensor, scalar last
    mask = trial['movement']
    filt = heading_inclination_errors(rec.q * _CONJ, truth).rms_deg(mask)
    smo = heading_inclination_errors(smooth.q * _CONJ, truth).rms_deg(mask)
    peers = json.loads((BROAD / 'results_madgwick_average_rmse.json').read_text())['trials'][
        '02_undisturbed_slow_rotation_B'
    ]
    mahony = json.loads((BROAD / 'results_mahony_average_rmse.json').read_text())['trials'][
        '02_undisturbed_slow_rotation_B'
    ]
    with capsys.disabled():
        print(
            f'\nBROAD 02: causal filter total/heading/inclination {filt[0]:.3f}/{filt[1]:.3f}/{filt[2]:.3f}°, smoother {smo[0]:.3f}/{smo[1]:.3f}/{smo[2]:.3f}°'
        )
        m_, h_ = peers['tagp_parameters'], mahony['tagp_parameters']
        print(
            f'published: Madgwick {m_["total_rmse_deg"]:.3f}/{m_["heading_rmse_deg"]:.3f}/{m_["inclination_rmse_deg"]:.3f}°, Mahony {h_["total_rmse_deg"]:.3f}/{h_["heading_rmse_deg"]:.3f}/{h_["inclination_rmse_deg"]:.3f}°'
        )
    assert filt[0] <= 1.4
    assert smo[0] <= 1.0
    # the accelerometer's gate and disturbance test rejected some samples, all recorded
    decisions = rec.decision['accelerometer']
    assert (decisions >= 0).all() and (decisions > 0).sum() > 0
