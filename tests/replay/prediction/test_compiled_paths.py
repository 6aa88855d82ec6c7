"""The compiled paths of predicted attitude against independent constructions.

scipy's ``Rotation`` and ``Slerp``, a tighter numerical integration of the orbit, and the
theory's own rate formula written with numpy.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation, Slerp

from replay.prediction.attitude_kernels import harmonic_tables
from replay.prediction.attitude_provider import interpolate_attitude, make_continuous_nan
from replay.prediction.bois_theory import HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, BoisTheory
from sensors.orbit import KeplerJ2Orbit, two_body_j2_acceleration

T0 = 1_782_000_000 * 10**9


def test_bois_attitude_is_scipys_intrinsic_xyz_and_its_rate_is_equation_1():
    theory = BoisTheory(250.0, 280.0, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, t0_ns=T0)
    t = T0 + np.arange(0, 7200 * 10**9, 7 * 10**9, dtype=np.int64)
    state = theory.attitude(t)
    ang, rates = theory.angles(t)
    expected = Rotation.from_euler('XYZ', ang).inv()  # oxyz_from_body = Rx Ry Rz, intrinsic
    err = (Rotation.from_quat(state.body_from_gcrf_xyzw) * expected.inv()).magnitude()
    assert err.max() < 1e-12
    np.testing.assert_allclose(state.omega_body, theory.body_rate(ang, rates), atol=1e-15)


def test_harmonic_tables_are_numpys_sin_and_cos():
    angle = np.random.default_rng(1).uniform(-100.0, 100.0, 2000)
    sin, cos = harmonic_tables(angle, 25)
    k = np.arange(1, 26)[:, None]
    np.testing.assert_allclose(sin, np.sin(k * angle), rtol=0, atol=1e-12)
    np.testing.assert_allclose(cos, np.cos(k * angle), rtol=0, atol=1e-12)


def test_linear_interpolation_is_scipys_slerp_with_the_segment_rate():
    rng = np.random.default_rng(3)
    nodes = T0 + np.arange(40, dtype=np.int64) * 10**10
    truth = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.2, (40, 3)), axis=0))
    t = np.sort(rng.integers(nodes[0], nodes[-1], 5000))
    q, w = interpolate_attitude(nodes, truth.as_quat(), t, method='LINEAR')
    ref = Slerp((nodes - T0) * 1e-9, truth)((t - T0) * 1e-9)
    assert (Rotation.from_quat(q) * ref.inv()).magnitude().max() < 1e-12
    seg = np.searchsorted(nodes, t, side='right') - 1
    step = truth[seg + 1] * truth[seg].inv()  # body_next_from_body_prev, constant rate
    np.testing.assert_allclose(w, -step.as_rotvec() / 10.0, atol=1e-13)


def test_lagrange_and_hermite_recover_a_uniform_rotation():
    axis = np.array([0.2, 0.3, 0.9]) / np.linalg.norm([0.2, 0.3, 0.9])
    nodes = T0 + np.arange(60, dtype=np.int64) * 10**10
    rate = 0.01  # rad/s: body_from_ref(t) = exp(−ω t) ⊗ …, ω_body = rate · axis
    truth = Rotation.from_rotvec(-np.outer((nodes - T0) * 1e-9 * rate, axis))
    t = np.linspace(nodes[0], nodes[-1], 3001).astype(np.int64)
    exact = Rotation.from_rotvec(-np.outer((t - T0) * 1e-9 * rate, axis))
    for method, degree, omega in (
        ('LAGRANGE', 7, None),
        ('HERMITE', 3, np.tile(rate * axis, (60, 1))),
    ):
        q, w = interpolate_attitude(
            nodes, truth.as_quat(), t, method=method, degree=degree, node_omega=omega
        )
        assert (Rotation.from_quat(q) * exact.inv()).magnitude().max() < 1e-8, method
        np.testing.assert_allclose(w, np.tile(rate * axis, (t.size, 1)), atol=1e-8)


def test_hemisphere_continuity_skips_nan_rows():
    q = Rotation.from_rotvec(np.outer(np.linspace(0, 6, 50), [0, 0, 1])).as_quat()
    q[1::2] *= -1
    q[10:14] = np.nan
    out = make_continuous_nan(q)
    ok = np.isfinite(out[:, 0])
    assert np.all(np.einsum('ij,ij->i', out[ok][1:], out[ok][:-1]) > 0)
    assert np.isnan(out[10:14]).all()
    assert (Rotation.from_quat(out[ok]) * Rotation.from_quat(q[ok]).inv()).magnitude().max() < 1e-12


def test_orbit_at_many_epochs_is_the_dense_output_and_matches_a_tighter_integration():
    for a, e in ((7_078e3, 0.001), (26_000e3, 0.7)):
        orbit = KeplerJ2Orbit.from_elements(T0, a, e, np.radians(63.4), 0.3, 0.2, 0.0)
        t = T0 + np.arange(-100_000, 400_000, dtype=np.int64) * 10**8  # the compiled path
        r, v = orbit.state_gcrf(t)
        pick = np.r_[np.arange(0, t.size, 1999), t.size - 1]  # same span: same integration
        few_r, few_v = orbit.state_gcrf(t[pick])  # scipy's OdeSolution itself
        np.testing.assert_allclose(r[pick], few_r, rtol=0, atol=1e-6)
        np.testing.assert_allclose(v[pick], few_v, rtol=0, atol=1e-9)
        dt = (t[pick] - T0) * 1e-9
        ahead = dt >= 0
        ref = solve_ivp(
            lambda _, y: np.concatenate([y[3:], two_body_j2_acceleration(y[:3])]),
            (0.0, dt[-1]), np.concatenate([orbit.r0_gcrf, orbit.v0_gcrf]),
            method='DOP853', rtol=1e-13, atol=1e-9, t_eval=dt[ahead],
        ).y.T  # fmt: skip
        assert np.abs(r[pick][ahead] - ref[:, :3]).max() < 0.1, (a, e)  # m, over 11 h
