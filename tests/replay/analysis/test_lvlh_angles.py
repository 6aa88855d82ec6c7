"""The report's LVLH roll, pitch and yaw against hand-built frames and rotation matrices."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from replay.analysis.attitude_comparison import lvlh_cardan_angles
from sensors.orbit import KeplerJ2Orbit
from sensors.timescales import utc_ns_from_iso


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_known_roll_pitch_yaw_are_recovered_on_an_inclined_eccentric_orbit():
    t0 = utc_ns_from_iso('2026-06-21T06:00:00')
    orbit = KeplerJ2Orbit.from_elements(t0, 7.0e6, 0.05, np.radians(98.0), 0.3, 1.1, 0.2)
    t = t0 + np.arange(0, 6000, 500, dtype=np.int64) * 10**9
    r, v = orbit.state_gcrf(t)
    rng = np.random.default_rng(3)
    rpy = np.column_stack(
        [rng.uniform(-1.0, 1.0, t.size), rng.uniform(-1.2, 1.2, t.size), rng.uniform(-3, 3, t.size)]
    )
    q = []
    for k in range(t.size):
        z = -r[k] / np.linalg.norm(r[k])
        h = np.cross(r[k], v[k])
        y = -h / np.linalg.norm(h)
        lvlh_from_gcrf = np.vstack([np.cross(y, z), y, z])
        lvlh_from_body = _rz(rpy[k, 2]) @ _ry(rpy[k, 1]) @ _rx(rpy[k, 0])
        q.append(Rotation.from_matrix(lvlh_from_body.T @ lvlh_from_gcrf).as_quat())
    got = lvlh_cardan_angles(orbit, t, np.array(q))
    np.testing.assert_allclose(got, rpy, atol=1e-9)


def test_nan_attitude_rows_give_nan_angles():
    t0 = utc_ns_from_iso('2026-06-21T06:00:00')
    orbit = KeplerJ2Orbit.from_elements(t0, 7.0e6, 0.0, 1.0, 0.0, 0.0, 0.0)
    q = np.array([[0.0, 0.0, 0.0, 1.0], [np.nan] * 4])
    got = lvlh_cardan_angles(orbit, np.array([t0, t0 + 10**9]), q)
    assert np.all(np.isfinite(got[0])) and np.all(np.isnan(got[1]))
