"""The quaternion reading decided from the gyro: never wrong, and silent only where it cannot tell.

The motions are generated here, apart from the simulator: a random initial attitude, a body
rate whose axis and size wander (sums of random sinusoids), scaled to an RMS rate drawn
log-uniformly from 0.01 °/s to 10 °/s; the attitude integrated by exact rotation steps
(scipy), the gyro given a constant bias of up to 0.02 °/s, white noise and 10 Hz sampling,
the quaternion 20″ of noise at 2 Hz, then rewritten in each of the four readings.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reconstruct.attitude_conventions import (
    body_from_gcrf_xyzw,
    detect_convention,
    gyro_attitude,
)

READINGS = [
    ('last', 'body_from_gcrf'),
    ('last', 'gcrf_from_body'),
    ('first', 'body_from_gcrf'),
    ('first', 'gcrf_from_body'),
]


def written_as(q_body_from_gcrf: np.ndarray, scalar: str, direction: str) -> np.ndarray:
    """Rows as a log would carry them in a reading (the inverse of ``body_from_gcrf_xyzw``)."""
    q = np.array(q_body_from_gcrf)
    if direction == 'gcrf_from_body':
        q = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return q[:, [3, 0, 1, 2]] if scalar == 'first' else q


def random_motion(seed: int, rms_deg_s: float, duration_s: float = 1200.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 0.1)
    w = np.zeros((t.size, 3))
    for axis in range(3):
        for _ in range(3):
            w[:, axis] += rng.normal() * np.sin(
                2 * np.pi * t / rng.uniform(60, 900) + rng.uniform(0, 6.3)
            )
        w[:, axis] += rng.normal() * 0.5
    w *= np.radians(rms_deg_s) / np.sqrt(np.mean(np.sum(w**2, axis=1)))
    steps = Rotation.from_rotvec(-w[:-1] * 0.1)
    q = np.empty((t.size, 4))
    att = Rotation.random(random_state=rng)
    q[0] = att.as_quat()
    for i in range(t.size - 1):  # exact for a rate held over each 0.1 s step
        att = steps[i] * att
        q[i + 1] = att.as_quat()
    t_ns = np.round(t * 1e9).astype(np.int64)
    bias = rng.normal(size=3)
    bias *= np.radians(rng.uniform(0, 0.02)) / np.linalg.norm(bias)
    gyro = w + bias + rng.normal(scale=2e-5 / np.sqrt(0.1), size=w.shape)
    star = slice(None, None, 5)
    noise = Rotation.from_rotvec(rng.normal(scale=np.radians(20 / 3600), size=(t.size, 3)))
    q_meas = (noise * Rotation.from_quat(q)).as_quat()[star]
    return t_ns, gyro, t_ns[star], q_meas


def test_gyro_attitude_equals_a_step_by_step_product():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.15, 500))
    t_ns = np.round(t * 1e9).astype(np.int64)
    w = rng.normal(scale=0.3, size=(500, 3))
    at = t_ns[0] + np.array([0, 7, 123_456_789, int(30e9), int(t_ns[-1] - t_ns[0])])
    got = gyro_attitude(t_ns, w, at)
    for k, tk in enumerate(at):
        ref = Rotation.identity()
        for i in range(499):
            lo, hi = t_ns[i], min(t_ns[i + 1], tk)
            if hi <= lo:
                break
            ref = Rotation.from_rotvec(-w[i] * (hi - lo) * 1e-9) * ref
        assert (got[k] * ref.inv()).magnitude() < 1e-12


def test_reading_round_trip_of_the_rewriting():
    q = Rotation.random(20, random_state=4).as_quat()
    for scalar, direction in READINGS:
        back = body_from_gcrf_xyzw(written_as(q, scalar, direction), scalar, direction)
        assert np.allclose(back, q, atol=1e-15)


@pytest.mark.parametrize('seed', range(52))
def test_random_motions_in_every_reading(seed: int):
    rms = float(10 ** np.random.default_rng(seed).uniform(-2, 1))  # 0.01 to 10 °/s
    t_g, gyro, t_q, q = random_motion(seed, rms)
    for scalar, direction in READINGS:
        d = detect_convention(t_g, gyro, t_q, written_as(q, scalar, direction))
        assert d.fits, d.reason
        if d.decided:
            assert (d.scalar, d.direction) == (scalar, direction), d.reason
        else:
            assert 'too little' in d.reason  # it says why instead of guessing
        if rms >= 0.05:  # a few degrees of attitude change over the stream are enough
            assert d.decided, d.reason


def test_slow_and_fast_extremes_are_covered():
    rates = [float(10 ** np.random.default_rng(s).uniform(-2, 1)) for s in range(52)]
    assert min(rates) < 0.02 and max(rates) > 5.0


def test_a_still_attitude_is_not_decided():
    t_g, gyro, t_q, q = random_motion(1, 1e-6)
    d = detect_convention(t_g, gyro, t_q, q)
    assert not d.decided and d.fits and 'too little' in d.reason
    assert len(d.evidence) == 4 and d.baselines > 50


def test_a_quaternion_of_another_motion_fits_no_reading():
    t_g, gyro, t_q, _ = random_motion(5, 1.0)
    _, _, _, other = random_motion(6, 1.0)
    d = detect_convention(t_g, gyro, t_q, other)
    assert not d.fits and 'no reading agrees' in d.reason


def test_a_gyro_gap_is_not_taken_for_evidence():
    t_g, gyro, t_q, q = random_motion(8, 1.0)
    # 840 s of 1200 without the gyro: 70 % of the increments would cross it, past what a
    # median's robustness absorbs
    keep = (t_g < t_g[0] + int(300e9)) | (t_g > t_g[0] + int(1140e9))
    d = detect_convention(t_g[keep], gyro[keep], t_q, q)
    assert d.decided and (d.scalar, d.direction) == ('last', 'body_from_gcrf'), d.reason
    assert d.evidence[0].scatter_rad_s < 1e-4
