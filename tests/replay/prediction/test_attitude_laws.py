"""Attitude laws against independent constructions, and their rates against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_laws import (
    InertialLaw,
    LocalOrbitalLaw,
    ScanningLaw,
    SpinLaw,
    SunPointingLaw,
    TargetPointingLaw,
    YawSteeringLaw,
    nadir_pointing,
)
from sensors.ephemerides import sun_position_gcrf
from sensors.orbit import KeplerJ2Orbit
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-06-21T06:00:00')
ORBIT = KeplerJ2Orbit.from_elements(T0, 7_078e3, 0.001, np.radians(98.2), 0.3, 0.4, 0.0)
T = T0 + np.arange(0, 6000, 10, dtype=np.int64) * 10**9


def _rotation(state):
    return Rotation.from_quat(state.body_from_gcrf_xyzw)


def _fd_rate(state, h_s=10.0):
    r = _rotation(state)
    return -(r[1:] * r[:-1].inv()).as_rotvec() / h_s, 0.5 * (
        state.omega_body[1:] + state.omega_body[:-1]
    )


def test_nadir_pointing_is_the_lvlh_frame_built_with_plain_numpy():
    r, v = ORBIT.state_gcrf(T)
    z = -r / np.linalg.norm(r, axis=1, keepdims=True)
    h = np.cross(r, v)
    y = -h / np.linalg.norm(h, axis=1, keepdims=True)
    x = np.cross(y, z)
    rows = np.stack([x, y, z], axis=1)  # body axes in GCRF = body_from_gcrf
    state = nadir_pointing(ORBIT).attitude(T)
    assert np.max((_rotation(state) * Rotation.from_matrix(rows).inv()).magnitude()) < 1e-12
    # the rate: |h|/r² about −y, plus the J2 roll about the radius
    assert np.allclose(
        state.omega_body[:, 1], -np.linalg.norm(h, axis=1) / np.sum(r * r, axis=1), rtol=1e-9
    )


@pytest.mark.parametrize(
    'law',
    [
        nadir_pointing(ORBIT),
        LocalOrbitalLaw(ORBIT, 'qsw', Rotation.from_euler('zx', [10, 5], degrees=True)),
        LocalOrbitalLaw(ORBIT, 'tnw'),
        SunPointingLaw(ORBIT),
        YawSteeringLaw(ORBIT),
        TargetPointingLaw(ORBIT, (4.0e6, 1.0e6, 4.8e6)),
        SpinLaw((0.0, 0.6, 0.8), 0.1, T0),
        ScanningLaw(T0),
        InertialLaw(Rotation.from_euler('xyz', [0.1, 0.2, 0.3])),
    ],
    ids=lambda law: type(law).__name__,
)
def test_rates_agree_with_the_attitude_history(law):
    fd, mean = _fd_rate(law.attitude(T))
    # the 10 s central difference of the attitude vs the law's own rate (mid-interval mean)
    assert np.max(np.abs(fd - mean)) < 1e-5


def test_sun_pointing_and_yaw_steering_geometry():
    r, _ = ORBIT.state_gcrf(T)
    sun = sun_position_gcrf(T) - r
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    body_sun = _rotation(SunPointingLaw(ORBIT).attitude(T)).apply(sun)
    assert np.allclose(body_sun, [0, 0, 1], atol=1e-12)
    yaw = _rotation(YawSteeringLaw(ORBIT).attitude(T))
    s_body = yaw.apply(sun)
    earth = yaw.apply(-r / np.linalg.norm(r, axis=1, keepdims=True))
    assert np.allclose(earth, [0, 0, 1], atol=1e-12)  # still nadir pointing
    assert np.max(np.abs(s_body[:, 1])) < 1e-12 and np.all(s_body[:, 0] >= 0)  # Sun in x–z, +x side


def test_spin_law_turns_at_its_rate_about_its_axis():
    law = SpinLaw((0.0, 0.6, 0.8), 0.1, T0, phase_rad=0.3)
    r = _rotation(law.attitude(T))
    assert np.allclose(r.inv().apply([0, 0, 1.0]), [0, 0.6, 0.8], atol=1e-12)  # body z on the axis
    step = (r[1:] * r[:-1].inv()).magnitude()
    assert np.allclose(step, (0.1 * 10) % (2 * np.pi), atol=1e-12)


def test_hipparcos_scanning_law():
    law = ScanningLaw(T0)
    t = T0 + np.arange(0, 120 * 86400, 3600, dtype=np.int64) * 10**9
    state = law.attitude(t)
    z = _rotation(state).inv().apply([0, 0, 1.0])
    s = sun_position_gcrf(t)
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    assert np.allclose(np.degrees(np.arccos(np.sum(z * s, axis=1))), 43.0, atol=1e-9)
    # one turn in 2.13 h about z (plus the axis's own revolution, ν̇ cos ξ ≈ 1e-6 rad/s)
    assert np.allclose(state.omega_body[:, 2], 2 * np.pi / (2.13 * 3600), rtol=2e-3)
    # the spin axis revolves about the Sun in 57 days: it is back (relative to the Sun) after one period
    axis = law.spin_axis_gcrf(np.array([T0, T0 + 57 * 86400 * 10**9]))
    sun = sun_position_gcrf(np.array([T0, T0 + 57 * 86400 * 10**9]))
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    north = np.array([0.0, -np.sin(np.radians(23.4392911)), np.cos(np.radians(23.4392911))])
    phase = [
        np.arctan2(
            a @ np.cross(s, np.cross(north, s)) / np.linalg.norm(np.cross(north, s)),
            a @ np.cross(north, s) / np.linalg.norm(np.cross(north, s)),
        )
        for a, s in zip(axis, sun, strict=True)
    ]
    assert abs((phase[1] - phase[0] + np.pi) % (2 * np.pi) - np.pi) < 1e-9


def test_unknown_local_frame_is_an_error():
    with pytest.raises(ValueError, match='expected a frame among'):
        LocalOrbitalLaw(ORBIT, 'enu')
