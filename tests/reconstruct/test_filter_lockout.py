"""The filter's defaults on a gyro + star-tracker pass written here, apart from the simulator:
a tumble at 0.5°/s (the attitude crosses 180° from the reference frame every few minutes), a
+0.02°/s gyro bias step, a 600 s tracker outage. With its default settings the filter must
never stay locked out: where the tracker is rejected for longer than ``lockout_s`` it tests
the drift hypothesis, recovers, and says so (``FilterRecord.lockouts``); filter and smoother
stay inside their 3σ ellipsoid on ≥ 99 % of epochs (χ²₃ 99.73 %: 14.16).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import FilterSettings, QuaternionMeasurements, run_mekf
from reconstruct.attitude_smoother import rts_smooth

CHI2_3_9973 = 14.156


STEP_RAD_S = np.radians(0.02)


def tumbling_pass(step_rad_s=STEP_RAD_S, outage=(900.0, 1500.0), seed=3):
    """10 Hz gyro, 2 Hz tracker (2e-5 rad), truth by exact steps of the held rate."""
    rng = np.random.default_rng(seed)
    dt, n = 0.1, 18_000
    t_s = np.arange(n) * dt
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    w = np.radians(0.5) * axis + np.radians(0.05) * np.column_stack(
        [np.sin(t_s / 40), np.cos(t_s / 55), np.sin(t_s / 70 + 1)]
    )
    steps = Rotation.from_rotvec(-w[:-1] * dt)  # body_from_gcrf: R(t + dt) = exp(−[ω] dt) R(t)
    r = [Rotation.from_rotvec(rng.normal(size=3))]
    for s in steps:
        r.append(s * r[-1])
    truth = Rotation.concatenate(r)
    bias = np.where((t_s >= 300.0)[:, None], [1e-5 + step_rad_s, -2e-5, 1e-5], [1e-5, -2e-5, 1e-5])
    gyro = w + bias + rng.normal(0, 5e-6 / np.sqrt(dt), (n, 3))
    st = np.full((n, 4), np.nan)
    rows = np.arange(0, n, 5)
    rows = rows[(t_s[rows] < outage[0]) | (t_s[rows] >= outage[1])]
    st[rows] = (Rotation.from_rotvec(rng.normal(0, 2e-5, (rows.size, 3))) * truth[rows]).as_quat()
    t_ns = 1_700_000_000_000_000_000 + np.round(t_s * 1e9).astype(np.int64)
    return t_ns, gyro, st, truth


def _inside(q, p, truth) -> float:
    err = (truth * Rotation.from_quat(q).inv()).as_rotvec()
    nees = np.einsum('ni,nij,nj->n', err, np.linalg.inv(p[:, :3, :3]), err)
    return float(np.mean(nees <= CHI2_3_9973))


#: What a mission would state for this gyro (its ARW, a fibre-optic gyro's bias walk): tight
#: enough that, without the lock-out test, the bias step drives the filter off the tracker
#: for good (601 of 2400 readings accepted, 9.8° error).
TUNED = {'gyro_noise': 5e-6, 'bias_walk': 1e-7, 'initial_bias_sigma': 1e-4}


@pytest.fixture(scope='module', params=['defaults', 'tuned'])
def run(request):
    t_ns, gyro, st, truth = tumbling_pass()
    meas = [QuaternionMeasurements('star_tracker', st, np.eye(3) * 2e-5**2)]
    first = np.flatnonzero(np.isfinite(st[:, 0]))[0]
    settings = FilterSettings(**TUNED) if request.param == 'tuned' else None
    rec = run_mekf(t_ns, gyro, meas, st[first], settings=settings)
    return request.param, rec, rts_smooth(rec), truth, t_ns


def test_never_stay_locked_out(run):
    _, rec, _, _, t_ns = run
    accepted = rec.decision['star_tracker'] == 0
    read = rec.decision['star_tracker'] >= 0
    # after the bias step and after the outage the tracker is accepted again
    late = (t_ns > t_ns[0] + 1600e9) & read
    assert accepted[late].mean() > 0.99
    assert accepted[read].mean() > 0.99


def test_stay_inside_their_3_sigma(run):
    name, rec, sm, truth, _ = run
    filt, smooth = _inside(rec.q, rec.p, truth), _inside(sm.q, sm.p, truth)
    print(
        f'\ngyro + tracker, bias step and outage, {name}: inside 3σ filter {filt:.4f}, '
        f'smoother {smooth:.4f}; lockouts {[(lk["epoch"], round(lk["drift_rad"], 5)) for lk in rec.lockouts]}'
    )
    assert filt >= 0.99 and smooth >= 0.99


def test_the_lockout_is_recorded_with_its_drift():
    t_ns, gyro, st, _ = tumbling_pass()
    meas = [QuaternionMeasurements('star_tracker', st, np.eye(3) * 2e-5**2)]
    rec = run_mekf(t_ns, gyro, meas, st[0], settings=FilterSettings(**TUNED))
    assert len(rec.lockouts) >= 1
    lk = rec.lockouts[0]
    assert lk['sensor'] == 'star_tracker' and lk['drift_rad'] > np.radians(0.1)
    assert lk['rejected_for_s'] >= FilterSettings().lockout_s
    # dated: the step at 300 s, the tracker rejected from a few seconds after it
    assert 300.0 < (t_ns[lk['epoch']] - t_ns[0]) * 1e-9 < 300.0 + 2 * FilterSettings().lockout_s
    off = run_mekf(t_ns, gyro, meas, st[0], settings=FilterSettings(**TUNED, lockout_s=None))
    assert (off.decision['star_tracker'] == 0).mean() < (rec.decision['star_tracker'] == 0).mean()


def test_no_lockout_without_a_fault():
    t_ns, gyro, st, _ = tumbling_pass(step_rad_s=0.0, outage=(900.0, 900.0))
    meas = [QuaternionMeasurements('star_tracker', st, np.eye(3) * 2e-5**2)]
    rec = run_mekf(t_ns, gyro, meas, st[0], settings=FilterSettings(**TUNED))
    assert rec.lockouts == []


def test_first_lockout_counts_readings_and_time():
    from reconstruct.attitude_filter import first_lockout

    t = np.arange(100, dtype=np.int64) * 1_000_000_000
    d = np.full(100, -1, np.int8)
    d[:10] = 0
    d[10:60:10] = 1  # five rejections, 10 s apart: the fifth at 50 s, 41 s after the last accepted
    assert first_lockout(d, t, 0, 30_000_000_000) == (50, 9)
    assert first_lockout(d, t, 0, 45_000_000_000) is None  # not long enough
    d[30] = 0
    assert first_lockout(d, t, 0, 30_000_000_000) is None  # accepted in between
