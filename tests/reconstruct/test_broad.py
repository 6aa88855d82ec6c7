"""Real data: BROAD trials against their optical truth, with BROAD's error measure (no heading
offset removed; RMS over the `movement` samples, NaN truth rows excluded).

``estimate_orientation`` with its defaults (chosen on trials 02, 05, 10, 24, 30 and 35; the
same for every trial). The bounds are the peers' figures on the same trials, not ours: VQF
2.1.2's (Laidig and Seel 2023) causal and offline RMSE, measured with ``tests/bench/bench_broad.py``
(VQF's defaults are fixed, so these are its published algorithm's results), and the 1.25 ×
VQF-offline ceiling per trial of issue 17.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from reconstruct.error_metrics import heading_inclination_errors
from reconstruct.imu_orientation import estimate_orientation, orientation_run
from tests.conftest import DATA

BROAD = DATA / 'imu-ground-truth-broad'
#: VQF 2.1.2, 9D, defaults: (causal, offline) total RMSE, degrees
VQF = {
    '02_undisturbed_slow_rotation_B': (1.382, 1.014),
    '15_undisturbed_fast_translation_A': (2.309, 2.804),
    '30_disturbed_stationary_magnet_C': (2.574, 4.299),
    '32_disturbed_attached_magnet_1cm': (7.673, 1.713),
}


def _load(name: str) -> dict:
    with h5py.File(BROAD / f'{name}.hdf5') as f:
        d = {k: f[k][:] for k in ('imu_gyr', 'imu_acc', 'imu_mag', 'opt_quat', 'movement')}
        d['rate'] = float(f.attrs['sampling_rate'])
    d['truth'] = d['opt_quat'][:, [1, 2, 3, 0]]  # enu_from_imu, scalar last
    d['movement'] = d['movement'].astype(bool).reshape(-1)
    return d


@pytest.fixture(scope='module')
def trial():
    return _load('02_undisturbed_slow_rotation_B')


def _rms(q, d):
    return heading_inclination_errors(q, d['truth']).rms_deg(d['movement'])


def test_broad_trial_02(trial, capsys):
    args = trial['imu_gyr'], trial['imu_acc'], trial['imu_mag'], trial['rate']
    filt = _rms(estimate_orientation(*args), trial)
    smo = _rms(estimate_orientation(*args, smooth=True), trial)
    peers = json.loads((BROAD / 'results_madgwick_average_rmse.json').read_text())['trials'][
        '02_undisturbed_slow_rotation_B'
    ]
    mahony = json.loads((BROAD / 'results_mahony_average_rmse.json').read_text())['trials'][
        '02_undisturbed_slow_rotation_B'
    ]
    with capsys.disabled():
        print(
            f'\nBROAD 02: causal total/heading/inclination {filt[0]:.3f}/{filt[1]:.3f}/{filt[2]:.3f}°, smoothed {smo[0]:.3f}/{smo[1]:.3f}/{smo[2]:.3f}°'
        )
        m_, h_ = peers['tagp_parameters'], mahony['tagp_parameters']
        print(
            f'published: Madgwick {m_["total_rmse_deg"]:.3f}/{m_["heading_rmse_deg"]:.3f}/{m_["inclination_rmse_deg"]:.3f}°, Mahony {h_["total_rmse_deg"]:.3f}/{h_["heading_rmse_deg"]:.3f}/{h_["inclination_rmse_deg"]:.3f}°'
        )
    assert filt[0] <= 1.4
    assert smo[0] <= 1.0


def test_broad_6d_inclination(trial):
    """Without the magnetometer the inclination is still observed (the heading is not)."""
    q = estimate_orientation(trial['imu_gyr'], trial['imu_acc'], None, trial['rate'], smooth=True)
    _, _, inclination = _rms(q, trial)
    assert inclination <= 1.0


@pytest.mark.slow
def test_broad_trials_against_vqf(capsys):
    """Four trials (rotation, fast translation, a magnet near and one on the sensor)."""
    causal, smoothed = [], []
    for name, (vqf_causal, vqf_offline) in VQF.items():
        d = _load(name)
        args = d['imu_gyr'], d['imu_acc'], d['imu_mag'], d['rate']
        c = _rms(estimate_orientation(*args), d)[0]
        s = _rms(estimate_orientation(*args, smooth=True), d)[0]
        with capsys.disabled():
            print(f'\n{name}: ours {c:.3f} / {s:.3f}°, VQF {vqf_causal:.3f} / {vqf_offline:.3f}°')
        assert s <= 1.25 * vqf_offline, name
        causal.append(c)
        smoothed.append(s)
    vqf = np.array(list(VQF.values()))
    assert np.mean(smoothed) < vqf[:, 1].mean()
    assert np.mean(causal) < vqf[:, 0].mean()


def test_attached_magnet_is_rejected_and_its_lag_measured():
    """Trial 32: a magnet on the sensor from about 35 s to 95 s (the field's norm swings
    from 23 to 66 µT there, 44 µT elsewhere)."""
    d = _load('32_disturbed_attached_magnet_1cm')
    run = orientation_run(d['imu_gyr'], d['imu_acc'], d['imu_mag'], d['rate'], smooth=True)
    t = np.arange(len(d['imu_gyr'])) / d['rate']
    norm = np.linalg.norm(d['imu_mag'], axis=1)
    far = np.abs(norm / 44.4 - 1) > 0.2
    assert run.mag_disturbed[far].mean() > 0.99
    quiet = (t < 30) | (t > 130)
    assert run.mag_disturbed[quiet].mean() < 0.01
    # the magnetometer reports 3–5 samples (10–18 ms) behind the gyro on every BROAD trial
    assert 3 <= run.mag_lag_samples <= 5
    assert run.rest[t < 30].mean() > 0.9
