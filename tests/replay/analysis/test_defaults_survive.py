"""Defaults survive a hard gyro + star-tracker pass written apart from the simulator.

``tests/independent_pass.py`` (its own orbit, attitude law and noise; nothing from marmotte)
gives 100 minutes of an LVLH-pointing spacecraft whose attitude from GCRF passes 180° (where
an MRP or rotation-vector filter switches sets), a +0.02°/s gyro bias step at 2000 s and a
600 s star-tracker outage from 3000 s. Gyro at 10 Hz (ARW 3e-5 rad/√s), tracker at 2 Hz
(3e-5 rad across its boresight, 2e-4 about it).

- ``run_mekf`` with ``FilterSettings()`` as it stands, and with a noise model matched to the
  gyro (the case where a bias step locks a filter out, and the lock-out test must recover);
- the replay with the mission ``draft-mission`` writes from the log, no edit.

Each must never stay locked out and keep its smoothed error inside the 3σ ellipsoid
(χ²₃ ≤ 14.16, the 99.73 % quantile) on ≥ 99 % of epochs.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from reconstruct.attitude_filter import FilterSettings, run_mekf
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.filter_measurements import QuaternionMeasurements
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.cli import main
from tests.independent_pass import (
    IndependentPass,
    gyro_and_tracker,
    star_tracker_covariance,
    write_independent_pass,
)

STEP = np.radians(0.02) / np.sqrt(2)
PASS = IndependentPass(
    duration_s=6000.0,
    bias_step_s=2000.0,
    bias_step=(STEP, 0.0, -STEP),
    star_outage_s=(3000.0, 3600.0),
    vector_sensors=False,
)
ELLIPSOID = chi2.ppf(0.9973, 3)


def _inside(truth_xyzw, q_xyzw, p) -> float:
    """The fraction of epochs whose error (body axes) is inside the 3σ ellipsoid."""
    e = (Rotation.from_quat(truth_xyzw) * Rotation.from_quat(q_xyzw).inv()).as_rotvec()
    nees = np.einsum('ni,nij,nj->n', e, np.linalg.inv(p[:, :3, :3]), e)
    return float(np.mean(nees <= ELLIPSOID))


@pytest.fixture(scope='module')
def arrays():
    d = gyro_and_tracker(PASS, outage_s=PASS.star_outage_s)
    angle = np.degrees(Rotation.from_quat(d['truth']).magnitude())
    assert angle.max() > 179.9  # the pass does cross 180° from GCRF
    return d


@pytest.mark.parametrize(
    'settings',
    [FilterSettings(), FilterSettings(gyro_noise=3e-5, bias_walk=1e-6)],
    ids=['defaults', 'matched-noise'],
)
def test_run_mekf_survives(arrays, settings):
    d = arrays
    tracker = QuaternionMeasurements('star_tracker', d['star'], star_tracker_covariance(PASS))
    rec = run_mekf(d['t_ns'], d['gyro'], [tracker], d['star'][0], settings=settings)
    smooth = rts_smooth(rec)
    after = (d['t_ns'] - d['t_ns'][0]) * 1e-9 > 3600 + settings.lockout_s
    # accepted again after the outage, and after any lock-out at the bias step
    readings = rec.decision['star_tracker'][after]
    readings = readings[readings >= 0]
    assert (readings == 0).mean() > 0.99
    for lock in rec.lockouts:
        assert lock['rejected_for_s'] <= settings.lockout_s + 1.0
    assert _inside(d['truth'], smooth.q, smooth.p) >= 0.99
    assert _inside(d['truth'], rec.q, rec.p) >= 0.99


def test_the_drafted_replay_survives(tmp_path):
    log, mission = tmp_path / 'pass.mcap', tmp_path / 'mission.toml'
    truth = write_independent_pass(log, PASS)
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    res = run_replay(load_replay_inputs(log, mission))
    assert not [e for e in res.events if e.kind == 'filter_lockout']
    assert np.array_equal(res.fi.t_ns, truth['t_ns'])
    assert _inside(truth['body_from_gcrf_xyzw'], res.smoothed.q, res.smoothed.p) >= 0.99


def test_the_declared_gyro_sampling_reaches_the_filter(tmp_path):
    """``[filter] gyro_sample``: each step takes the sample of its own epoch, or the next."""
    from replay.analysis.pass_replay import filter_inputs

    log, mission = tmp_path / 'pass.mcap', tmp_path / 'mission.toml'
    write_independent_pass(log, IndependentPass(duration_s=120.0, vector_sensors=False))
    assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    text = mission.read_text()
    start = filter_inputs(load_replay_inputs(log, mission))
    declared = tmp_path / 'end.toml'
    declared.write_text(text.replace('[filter]\n', '[filter]\ngyro_sample = "interval_end"\n'))
    end = filter_inputs(load_replay_inputs(log, declared))
    # the tracker's epochs are gyro epochs: the grid is the gyro's
    assert np.array_equal(start.t_ns, end.t_ns)
    assert np.array_equal(end.gyro[:-1], start.gyro[1:])
