"""The rate-step detectors on synthetic series with a known step and anisotropic noise.

A star tracker at 2 Hz with 6″ across its boresight and 50″ about it: a 10″/s step of the
rate about the boresight is 0.07 of one reading's noise per reading, invisible in differenced
rates over a minute, and a clear kink of the attitude error.
"""

from __future__ import annotations

import numpy as np

from replay.analysis.gyro_bias_steps import detect_bias_steps
from replay.analysis.slope_changes import detect_slope_changes

ARCSEC = np.radians(1.0 / 3600.0)
BORESIGHT = np.array([0.6, 0.0, 0.8])


def _tracker_error(seed, step_rad_s=None, at_s=1000.0):
    rng = np.random.default_rng(seed)
    t_ns = np.arange(0, 2000 * 10**9, 5 * 10**8, dtype=np.int64)  # 2000 s at 2 Hz
    s = t_ns * 1e-9
    e = rng.normal(size=(t_ns.size, 3))
    along = (e @ BORESIGHT)[:, None] * BORESIGHT
    noise = 6 * ARCSEC * (e - along) + 50 * ARCSEC * along
    # a slow, smooth drift from the prediction (a model a little off): not a step
    drift = np.column_stack([2e-6 * s, 1e-4 * np.sin(s / 400.0), 0.0 * s])
    error = drift + noise
    if step_rad_s is not None:
        error += np.clip(s - at_s, 0.0, None)[:, None] * step_rad_s
    return t_ns, error


def test_a_step_about_the_boresight_is_found_and_dated():
    step = 10 * ARCSEC * BORESIGHT  # 10″/s about the boresight
    t_ns, error = _tracker_error(1, step)
    found = detect_slope_changes(t_ns, error, window_s=60.0, threshold_rad_s=5 * ARCSEC)
    assert len(found) == 1
    # dated by the two-line fit to a few readings (within ±2.5 s over 30 seeds, against
    # ±7 s at the peak of the statistic alone); the replay's gyro, searched ±10 s about it,
    # then dates it within a sample
    assert abs(found[0].t_ns * 1e-9 - 1000.0) <= 3.0
    assert np.linalg.norm(found[0].step_rad_s - step) < 2 * ARCSEC
    # the same readings differenced into rates: the step is lost in the boresight's noise
    rates = -np.diff(error, axis=0) / 0.5
    assert detect_bias_steps(t_ns[:-1], rates, window_s=60.0, threshold_rad_s=5 * ARCSEC) == []


def test_no_false_step_on_clean_series():
    false = 0
    for seed in range(20):
        t_ns, error = _tracker_error(100 + seed)
        false += len(detect_slope_changes(t_ns, error, window_s=60.0, threshold_rad_s=5 * ARCSEC))
    assert false == 0


def test_two_steps_are_two_changes_and_a_gap_is_not_one():
    t_ns, error = _tracker_error(3, 20 * ARCSEC * np.array([1.0, 0, 0]), at_s=600.0)
    error += np.clip(t_ns * 1e-9 - 1400.0, 0.0, None)[:, None] * 20 * ARCSEC * np.array([0, 1.0, 0])
    keep = (t_ns < 900 * 10**9) | (t_ns > 1000 * 10**9)  # a 100 s outage between them
    found = detect_slope_changes(t_ns[keep], error[keep], window_s=60.0, threshold_rad_s=5 * ARCSEC)
    assert [round(f.t_ns * 1e-9 / 10) * 10 for f in found] == [600, 1400]
