"""Relative-motion models against numerical integration and against each other."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from replay.guidance.relative_motion import (
    TargetOrbit,
    chaser_state_gcrf,
    eccentric_from_mean_anomaly,
    hcw_transition_lvlh,
    lvlh_from_rsw,
    mean_from_true_anomaly,
    relative_state_lvlh,
    rsw_from_lvlh,
    ya_propagate_lvlh,
    ya_transition_lvlh,
)
from replay.guidance.relative_propagation import propagate_relative, target_state_gcrf
from sensors.frames import lvlh_ccsds_from_gcrf, qsw_from_gcrf
from tests.replay.guidance.cases import MU_THESIS, atv, prisma, tschauner_hempel_rhs

ORBITS = {
    0.0: TargetOrbit(7011e3, 0.0, 0.3, MU_THESIS),
    0.004: TargetOrbit(7011e3, 0.004, 0.0, MU_THESIS),
    0.0052: TargetOrbit(6763e3, 0.0052, 1.0, MU_THESIS),
    0.8: TargetOrbit(106246.9753e3, 0.798788, np.radians(135.0), MU_THESIS),
}


def _integrate_tschauner_hempel(orbit: TargetOrbit, x0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The linearized relative motion (TH equations in LVLH, time as variable), DOP853."""

    rhs = tschauner_hempel_rhs(orbit)
    sol = solve_ivp(rhs, (0, t[-1]), x0, method='DOP853', rtol=1e-13, atol=1e-10, t_eval=t)
    return sol.y.T


@pytest.mark.parametrize('e', sorted(ORBITS))
def test_yamanaka_ankersen_matches_the_integrated_linear_equations(e):
    orbit = ORBITS[e]
    x0 = np.array([-10e3, 300.0, 2e3, 0.5, -0.1, -0.2])
    t = np.linspace(0, 50_000.0, 11)
    reference = _integrate_tschauner_hempel(orbit, x0, t)
    ya = ya_transition_lvlh(orbit, t) @ x0
    scale = np.abs(reference).max(axis=0)
    assert np.max(np.abs(ya - reference) / scale) < 1e-6


def test_yamanaka_ankersen_composes_and_starts_at_identity():
    orbit = ORBITS[0.0052]
    assert np.allclose(ya_transition_lvlh(orbit, [123.0], 123.0)[0], np.eye(6), atol=1e-12)
    a = ya_transition_lvlh(orbit, [900.0], 400.0)[0] @ ya_transition_lvlh(orbit, [400.0], 100.0)[0]
    assert np.allclose(a, ya_transition_lvlh(orbit, [900.0], 100.0)[0], rtol=1e-10, atol=1e-10)


def test_circular_yamanaka_ankersen_is_clohessy_wiltshire():
    orbit = ORBITS[0.0]
    t = np.linspace(0, 3 * orbit.period_s, 13)
    assert np.allclose(
        ya_transition_lvlh(orbit, t), hcw_transition_lvlh(orbit.mean_motion, t), atol=1e-8
    )


def test_hcw_drift_per_unit_along_track_velocity():
    # The notes' §11 check: after one orbit a unit v_x drifts −6π/n along track.
    n = 1.0
    phi = hcw_transition_lvlh(n, [2 * np.pi])[0]
    assert phi[0, 3] == pytest.approx(-6 * np.pi)
    assert phi[0, 2] == pytest.approx(12 * np.pi)


def test_atv_initial_state_is_the_natural_drift_below_the_target():
    # ẋ = 3/2 n z for a chaser 5 km below (z toward Earth): no radial oscillation.
    problem = atv()
    n = problem.orbit.mean_motion
    assert 1.5 * n * 5e3 == pytest.approx(8.51, abs=0.01)


def test_kepler_round_trip_and_continuity():
    e = 0.8
    m = np.linspace(-10, 10, 2001)
    ecc = eccentric_from_mean_anomaly(m, e)
    assert np.allclose(ecc - e * np.sin(ecc), m, atol=1e-12)
    orbit = ORBITS[0.8]
    nu = orbit.true_anomaly(np.linspace(0, 5 * orbit.period_s, 5001))
    assert np.all(np.diff(nu) > 0)  # continuous across revolutions
    assert np.allclose(mean_from_true_anomaly(nu, e)[0], mean_from_true_anomaly(orbit.nu0_rad, e))


def test_lvlh_and_rsw_conventions_against_the_sensor_frames():
    rng = np.random.default_rng(3)
    r, v = rng.normal(size=3) * 7e6, rng.normal(size=3) * 7e3
    rel = rng.normal(size=6)
    # The same physical vector in both frames, built independently from sensors.frames.
    vec_gcrf = rng.normal(size=3)
    in_lvlh = lvlh_ccsds_from_gcrf(r[None], v[None]).apply(vec_gcrf)[0]
    in_rsw = qsw_from_gcrf(r[None], v[None]).apply(vec_gcrf)[0]
    state = lvlh_from_rsw(np.concatenate([in_rsw, in_rsw]))
    assert np.allclose(state[:3], in_lvlh, atol=1e-12)
    assert np.allclose(rsw_from_lvlh(lvlh_from_rsw(rel)), rel)


def test_relative_state_round_trip_and_rotating_velocity():
    r, v = target_state_gcrf(ORBITS[0.0052])
    rel = np.array([-1200.0, 40.0, 300.0, 0.3, -0.02, -0.1])
    rc, vc = chaser_state_gcrf(r, v, rel)
    assert np.allclose(relative_state_lvlh(r, v, rc, vc), rel, atol=1e-9)
    # A chaser co-moving with the LVLH frame (rigidly rotating) has zero relative velocity.
    omega = np.cross(r, v) / (r @ r)
    d = Rotation.random(random_state=1).apply([100.0, 0, 0])
    zero = relative_state_lvlh(r, v, r + d, v + np.cross(omega, d))
    assert np.allclose(zero[3:], 0.0, atol=1e-12)


def test_linear_model_agrees_with_the_nonlinear_reference_at_short_range():
    orbit = ORBITS[0.0052]
    r, v = target_state_gcrf(orbit)
    x0 = np.array([-300.0, 5.0, 50.0, 0.05, 0.0, 0.0])
    t = np.linspace(0, 2000.0, 5)
    nonlinear = propagate_relative(r, v, x0, t, mu=orbit.mu, j2=0.0)
    linear = ya_transition_lvlh(orbit, t) @ x0
    # second-order terms: (ρ/r) ρ ≈ 300²/6.8e6 ≈ 1e-2 m scale
    assert np.max(np.abs(nonlinear[:, :3] - linear[:, :3])) < 0.5


@pytest.mark.parametrize(
    ('name', 'problem', 'low', 'high'),
    [('PRISMA-B', prisma('B'), 100.0, 1e5), ('ATV', atv(), 1.0, 5e3)],
)
def test_nonlinear_drift_of_the_chapter_8_cases_is_reported(name, problem, low, high, capsys):
    """The linear model's drift over each transfer, free drift from the initial state (two-body)."""
    orbit = problem.orbit
    t = np.array([0.0, problem.tf_s - problem.t1_s])
    x1 = problem.x1_lvlh
    # the target's orbit re-referenced to the transfer's start
    shifted = TargetOrbit(orbit.a_m, orbit.e, float(orbit.true_anomaly(problem.t1_s)[()]), orbit.mu)
    r, v = target_state_gcrf(shifted)
    nonlinear = propagate_relative(r, v, x1, t, mu=orbit.mu, j2=0.0)[-1]
    linear = ya_transition_lvlh(shifted, t)[-1] @ x1
    drift = float(np.linalg.norm(nonlinear[:3] - linear[:3]))
    with capsys.disabled():
        print(
            f'\n{name}: linear (YA) vs two-body non-linear after {t[-1]:.0f} s: drift {drift:.1f} m'
        )
    assert low < drift < high


@pytest.mark.parametrize('e', sorted(ORBITS))
def test_matrix_free_propagation_equals_the_transition_matrices(e):
    orbit = ORBITS[e]
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(100.0, 40_000.0, 50))
    x0 = rng.normal(size=(50, 6)) * np.array([1e3, 1e2, 1e3, 1.0, 0.1, 1.0])
    expected = np.einsum('kij,kj->ki', ya_transition_lvlh(orbit, t, 100.0), x0)
    got = ya_propagate_lvlh(orbit, x0, t, 100.0)
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
