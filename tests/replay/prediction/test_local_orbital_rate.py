"""The local orbital frame's rate from the orbit's own acceleration, against frames built in numpy.

References: the LVLH frame built from r and v with plain numpy at t ± h and differenced
(central difference, truncation ω̈h²/6 < 1e-13 rad/s at h = 0.5 s), and an orbit integrated
here with scipy (two-body + J2 + a constant out-of-plane push) for the interpolated case.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_laws import LocalOrbitalLaw, nadir_pointing
from sensors.orbit import (
    J2_EARTH,
    MODEL_ACCELERATION_ERROR_M_S2,
    MU_EARTH,
    R_EARTH,
    InterpolatedOrbit,
    KeplerJ2Orbit,
)
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-03-01T00:00:00')
H_S = 0.5


def numpy_lvlh(r: np.ndarray, v: np.ndarray) -> Rotation:
    """CCSDS LVLH as ``lvlh_from_gcrf``: z to the Earth's centre, y against the momentum."""
    z = -r / np.linalg.norm(r, axis=1, keepdims=True)
    h = np.cross(r, v)
    y = -h / np.linalg.norm(h, axis=1, keepdims=True)
    return Rotation.from_matrix(np.stack([np.cross(y, z), y, z], axis=1))


def differenced_rate(state_at, t_ns: np.ndarray) -> np.ndarray:
    """Body rate (N, 3) rad/s of the numpy frame by central differences of its attitude."""
    h = round(H_S * 1e9)
    after, before = numpy_lvlh(*state_at(t_ns + h)), numpy_lvlh(*state_at(t_ns - h))
    return -(after * before.inv()).as_rotvec() / (2 * H_S)


def test_keplerian_orbit_turns_about_the_momentum_only():
    orbit = KeplerJ2Orbit.from_elements(T0, 7_000e3, 0.01, np.radians(51.6), 0.2, 0.7, 0.3, j2=0.0)
    t = T0 + np.arange(0, 6000, 7, dtype=np.int64) * 10**9
    state = nadir_pointing(orbit).attitude(t)
    r, v = orbit.state_gcrf(t)
    expected = np.zeros((t.size, 3))
    expected[:, 1] = -np.linalg.norm(np.cross(r, v), axis=1) / np.sum(r * r, axis=1)
    # the old Earth-J2 default put a 1.5e-6 rad/s turn about the radius (z) here
    assert np.max(np.abs(state.omega_body - expected)) < 1e-12


@pytest.mark.parametrize('frame', ['lvlh', 'qsw'])
def test_j2_orbit_rate_equals_the_differenced_numpy_frame(frame):
    orbit = KeplerJ2Orbit.from_elements(T0, 6_900e3, 0.002, np.radians(97.5), 1.0, 0.1, 2.0)
    t = T0 + np.arange(10, 6000, 13, dtype=np.int64) * 10**9
    state = LocalOrbitalLaw(orbit, frame).attitude(t)
    if frame == 'qsw':
        # QSW is LVLH turned by a constant rotation: its rate in its own axes is that one's image
        lvlh = nadir_pointing(orbit).attitude(t)
        offset = (
            Rotation.from_quat(state.body_from_gcrf_xyzw[0])
            * Rotation.from_quat(lvlh.body_from_gcrf_xyzw[0]).inv()
        )
        reference = offset.apply(differenced_rate(orbit.state_gcrf, t))
    else:
        reference = differenced_rate(orbit.state_gcrf, t)
    radial = 2 if frame == 'lvlh' else 0  # J2 turns the orbit plane about the radius
    assert np.max(np.abs(reference[:, radial])) > 1e-7  # the J2 rate is there to be found
    assert np.max(np.abs(state.omega_body - reference)) < 1e-10


def _perturbed_orbit(push_m_s2: float):
    """Two-body + J2 + a constant push along the initial orbit normal, integrated with scipy."""
    orbit = KeplerJ2Orbit.from_elements(T0, 6_900e3, 0.001, np.radians(97.5), 1.0, 0.1, 2.0)
    r0, v0 = orbit.r0_gcrf, orbit.v0_gcrf
    normal = np.cross(r0, v0) / np.linalg.norm(np.cross(r0, v0))

    def rhs(_, y):
        r = y[:3]
        rn = np.linalg.norm(r)
        k = 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**5
        zz = 5 * r[2] ** 2 / rn**2
        a = -MU_EARTH * r / rn**3 + k * r * np.array([zz - 1, zz - 1, zz - 3])
        return np.concatenate([y[3:], a + push_m_s2 * normal])

    sol = solve_ivp(
        rhs, (0, 3000), np.concatenate([r0, v0]), method='DOP853', rtol=1e-12, atol=1e-7,
        dense_output=True,
    )  # fmt: skip

    def state_at(t_ns):
        y = sol.sol((np.asarray(t_ns) - T0) * 1e-9)
        return y[:3].T, y[3:].T

    return state_at


def test_interpolated_orbit_rate_within_the_stated_budget():
    # Telemetry-like samples every 10 s of an orbit whose force model is not ours: the
    # central term + J2 we assume misses its 1.2e-5 m/s² push (the budget's size).
    state_at = _perturbed_orbit(MODEL_ACCELERATION_ERROR_M_S2)
    ts = T0 + np.arange(0, 3001, 10, dtype=np.int64) * 10**9
    orbit = InterpolatedOrbit(ts, *state_at(ts))
    t = T0 + np.arange(60, 2900, 11, dtype=np.int64) * 10**9
    got = nadir_pointing(orbit).attitude(t).omega_body
    reference = differenced_rate(state_at, t)
    r, v = state_at(t)
    budget = np.max(
        np.linalg.norm(r, axis=1) * MODEL_ACCELERATION_ERROR_M_S2
        / np.linalg.norm(np.cross(r, v), axis=1)
    )  # fmt: skip
    err = np.abs(got - reference)
    assert budget < 2e-9
    # about the radius (LVLH z) the plane's turn carries the unmodelled push
    assert np.max(err[:, 2]) <= 1.05 * budget + 1e-11
    assert np.max(err[:, :2]) < 1e-10  # the others come from r and v alone
