"""Rigid-body dynamics and the free rigid body in closed form."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_dynamics import (
    ConstantTorque,
    FourierSunTorque,
    GravityGradientTorque,
    GyroscopicTorque,
    HarmonicTorque,
    RigidBody,
)
from replay.prediction.free_rigid_body import FreeRigidBody, elliptic_pi
from sensors.orbit import MU_EARTH, KeplerJ2Orbit

CASES = [
    ((1.0, 1.6, 2.3), (0.4, 0.1, 1.1)),  # the notes' check case (k² = 0.0493)
    ((300.0, 200.0, 341.0), (0.01, 0.02, 8e-4)),
    ((2.3, 1.6, 1.0), (1.1, 0.2, 0.3)),  # spin about the smallest moment
    ((5.0, 3.0, 4.0), (0.3, -0.5, 0.4)),  # the middle moment on the third axis
]


@pytest.mark.parametrize(('moments', 'omega0'), CASES)
def test_jacobi_solution_matches_integration_over_ten_nutation_periods(moments, omega0, capsys):
    q0 = Rotation.from_euler('xyz', [0.3, -0.2, 1.0])
    body = FreeRigidBody(moments, 0, q0, omega0)
    t = (np.linspace(0.0, 10 * body.nutation_period_s, 2001) * 1e9).astype(np.int64)
    closed = body.attitude(t)
    numeric = RigidBody(np.diag(moments)).propagate(
        0, q0.as_quat(), omega0, t, rtol=1e-13, atol=1e-15
    )
    err = np.max((closed.body_from_gcrf * numeric.body_from_gcrf.inv()).magnitude())
    with capsys.disabled():
        print(
            f'\nfree rigid body {moments}: nutation period {body.nutation_period_s:.3f} s, max attitude difference over 10 periods {err:.1e} rad'
        )
    assert err < 1e-9
    assert np.max(np.abs(closed.omega_body - numeric.omega_body)) < 1e-9 * np.linalg.norm(omega0)
    inertia = np.asarray(moments)
    energy = np.sum(inertia * closed.omega_body**2, axis=1)
    momentum = closed.body_from_gcrf.inv().apply(inertia * closed.omega_body)
    assert np.ptp(energy) / energy[0] < 1e-12
    assert (
        np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]) < 1e-12
    )


def test_elliptic_pi_against_quadrature():
    from scipy.integrate import quad

    for n, phi, m in [(-0.3, 0.7, 0.2), (0.5, 4.0, 0.6), (-2.0, -7.5, 0.05)]:
        ref, _ = quad(
            lambda th, n=n, m=m: 1 / ((1 - n * np.sin(th) ** 2) * np.sqrt(1 - m * np.sin(th) ** 2)),
            0,
            phi,
            epsabs=1e-14,
            limit=200,
        )
        assert float(elliptic_pi(n, np.array(phi), m)) == pytest.approx(ref, rel=1e-12)


def test_torques_and_jets():
    inertia = np.diag([10.0, 12.0, 15.0])
    q0 = np.array([0.0, 0.0, 0.0, 1.0])
    # a constant torque about z from rest: θ = ½ (N/I) t²
    prop = RigidBody(inertia, [ConstantTorque((0.0, 0.0, 1.5e-3))]).propagate(
        0, q0, [0, 0, 0], np.array([0, 10, 20]) * 10**9
    )
    assert prop.body_from_gcrf[2].magnitude() == pytest.approx(
        0.5 * 1.5e-3 / 15.0 * 20**2, rel=1e-10
    )
    # a jet is a rate jump at its epoch
    prop = RigidBody(inertia).propagate(
        0, q0, [0, 0, 0.01], np.array([0, 5, 15]) * 10**9, jets=[(10 * 10**9, [0, 0, 0.02])]
    )
    assert prop.omega_body[2, 2] == pytest.approx(0.03)
    assert prop.body_from_gcrf[2].magnitude() == pytest.approx(0.01 * 10 + 0.03 * 5, rel=1e-10)
    # gyroscopic reaction and harmonic torques conserve what they should: with h along ω, −ω∧h = 0
    w = [0.0, 0.0, 0.05]
    assert np.allclose(GyroscopicTorque((0.0, 0.0, 2.0))(0.0, q0, np.array(w)), 0.0)
    assert np.allclose(
        HarmonicTorque((1.0, 0, 0), 0.5, np.pi / 2)(0.0, q0, np.array(w)), 0.0, atol=1e-16
    )


def test_gravity_gradient_torque_formula():
    orbit = KeplerJ2Orbit.from_elements(0, 7_000e3, 0.0, 0.5, 0.0, 0.0, 0.0)
    inertia = np.diag([100.0, 200.0, 300.0])
    torque = GravityGradientTorque(inertia, orbit, 0)
    q = Rotation.from_euler('xyz', [0.2, 0.1, 0.3]).as_quat()
    r, _ = orbit.state_gcrf(np.array([0]))
    rb = Rotation.from_quat(q).apply(-r[0])  # satellite → Earth in body axes
    expected = 3 * MU_EARTH / np.linalg.norm(rb) ** 5 * np.cross(rb, inertia @ rb)
    assert np.allclose(torque(0.0, q, np.zeros(3)), expected, rtol=1e-12)


def test_fourier_sun_torque_depends_on_the_sun_azimuth():
    torque = FourierSunTorque(((0.0, [(1, 2.0, 0.0)]), (0.0, []), (0.0, [])), 0, (1.0, 0.0, 0.0))
    # body rotated by s about z: the Sun (GCRF +x) is seen at azimuth −s
    for s in (0.3, 1.0):
        q = Rotation.from_rotvec([0, 0, s]).as_quat()
        assert torque(0.0, q, np.zeros(3))[0] == pytest.approx(2.0 * np.sin(s))


def test_propagation_as_a_provider_agrees_with_the_closed_form():
    from replay.prediction.attitude_dynamics import DynamicsAttitude

    provider = DynamicsAttitude(
        RigidBody(np.diag([1.0, 1.6, 2.3])), 0, (0.0, 0.0, 0.0, 1.0), (0.4, 0.1, 1.1)
    )
    closed = FreeRigidBody((1.0, 1.6, 2.3), 0, Rotation.identity(), (0.4, 0.1, 1.1))
    t = np.array([5, -1, 3, 10], dtype=np.int64) * 10**9  # unsorted, one before t0
    state = provider.attitude(t)
    assert state.valid.tolist() == [True, False, True, True]
    ref = closed.attitude(t[state.valid])
    got = Rotation.from_quat(state.body_from_gcrf_xyzw[state.valid])
    assert np.max((got * ref.body_from_gcrf.inv()).magnitude()) < 1e-10
