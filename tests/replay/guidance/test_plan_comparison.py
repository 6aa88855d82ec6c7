"""Plan versus flight on simulated rendezvous passes (ATV-like homing, 1 Hz relative navigation)."""

from __future__ import annotations

import numpy as np
import pytest

from replay.guidance.impulse_planning import ImpulsePlan, rdv_dir
from replay.guidance.plan_comparison import compare_plan_to_flight, propagate_plan
from replay.guidance.plan_files import plan_from_dict
from replay.guidance.relative_motion import TargetOrbit
from replay.guidance.relative_propagation import propagate_relative, target_state_gcrf

SIGMA_POS, SIGMA_VEL = 0.5, 0.005  # relative GNSS-like navigation, m and m/s


def _plan():
    plan = plan_from_dict(
        {
            'target': {
                'epoch': '2026-03-01T00:00:00',
                'semi_major_axis_m': 6763e3,
                'eccentricity': 0.0052,
                'true_anomaly_deg': 0.0,
                'mu_m3_s2': 3.986e14,
            },
            'start': {'offset_s': 7, 'state_lvlh': [-30e3, 0, 5e3, 8.51, 0, 0]},
            'end': {
                'offset_s': 2707,
                'state_lvlh': [-3.5e3, 0, -100, 0, 0, 0],
                'box_lvlh': [40, 40, 40, 0.04, 0.04, 0.04],
            },
        }
    )
    return plan.with_impulses(rdv_dir(plan.problem(), 100).significant())


def _fly(plan, factors=(1.0, 1.0, 1.0), delays_s=(0.0, 0.0, 0.0), seed=1):
    imp = plan.impulses
    flown = ImpulsePlan(
        imp.t_s + np.array(delays_s), imp.dv_lvlh * np.array(factors)[:, None], 'flown'
    )
    t_s = np.arange(plan.t1_s, plan.tf_s + 0.5, 1.0)
    truth = propagate_plan(plan.orbit, plan.t1_s, plan.x1_lvlh, flown, t_s)
    rng = np.random.default_rng(seed)
    pos = truth[:, :3] + rng.normal(0, SIGMA_POS, (t_s.size, 3))
    vel = truth[:, 3:] + rng.normal(0, SIGMA_VEL, (t_s.size, 3))
    t_ns = plan.epoch_utc_ns + np.round(t_s * 1e9).astype(np.int64)
    return t_ns, pos, vel


def _compare(plan, t_ns, pos, vel):
    return compare_plan_to_flight(
        plan, t_ns, pos, vel, sigma_position_m=SIGMA_POS, sigma_velocity_m_s=SIGMA_VEL
    )


def test_plan_has_the_three_impulses_of_the_direct_method():
    assert _plan().impulses.t_s.size == 3


def test_a_plan_flown_exactly_shows_noise_level_deviations_and_no_event():
    plan = _plan()
    cmp = _compare(plan, *_fly(plan))
    rms = np.sqrt(np.mean(cmp.deviation_lvlh**2, axis=0))
    assert np.all(rms[:3] < 1.2 * SIGMA_POS) and np.all(rms[3:] < 1.2 * SIGMA_VEL)
    assert not cmp.events
    assert not cmp.outside_box.any()
    observed = [ex for ex in cmp.executed if ex.observed]
    assert len(observed) == 2  # the last impulse, at the end of the data, cannot be seen
    for ex in observed:
        assert (
            abs(ex.magnitude_ratio - 1)
            < 5 * np.linalg.norm(ex.sigma_dv_lvlh) / np.linalg.norm(ex.planned_dv_lvlh) + 1e-4
        )
        assert ex.residual_rms == pytest.approx(1.0, abs=0.1)
    assert np.all(np.abs(cmp.predicted_miss_lvlh[:3]) < 5.0)


def test_a_five_percent_under_burn_of_the_second_impulse_is_found(capsys):
    plan = _plan()
    cmp = _compare(plan, *_fly(plan, factors=(1.0, 0.95, 1.0)))
    second = cmp.executed[1]
    with capsys.disabled():
        print(
            f'\nunder-burn: executed {second.magnitude_ratio:.5f} of the planned {np.linalg.norm(second.planned_dv_lvlh):.4f} m/s '
            f'at {second.estimated_t_s:.1f} s (planned {second.planned_t_s:.1f} s); predicted miss '
            f'{np.round(cmp.predicted_miss_lvlh[:3], 1).tolist()} m'
        )
    assert second.epoch_error_s == pytest.approx(0.0, abs=1.0)
    assert second.magnitude_ratio == pytest.approx(0.95, abs=0.0095)  # within 1 % of the truth
    assert second.direction_error_rad < np.radians(0.5)
    kinds = [e.kind for e in cmp.events]
    assert 'impulse_misexecuted' in kinds and 'predicted_miss' in kinds
    event = next(e for e in cmp.events if e.kind == 'impulse_misexecuted')
    assert (
        abs(event.start_ns - (plan.epoch_utc_ns + round(second.planned_t_s * 1e9))) <= 1_000_000_000
    )
    assert event.values['impulse'] == 2
    # the predicted miss agrees with the truth propagated to the end
    flown = ImpulsePlan(
        plan.impulses.t_s, plan.impulses.dv_lvlh * np.array([[1.0], [0.95], [1.0]]), 'x'
    )
    truth_end = propagate_plan(plan.orbit, plan.t1_s, plan.x1_lvlh, flown, [plan.tf_s])[0]
    assert np.allclose(cmp.predicted_final_lvlh[:3], truth_end[:3], atol=3.0)


def test_a_late_impulse_is_found_at_its_executed_epoch():
    plan = _plan()
    cmp = _compare(plan, *_fly(plan, delays_s=(0.0, 12.0, 0.0)))
    second = cmp.executed[1]
    assert second.epoch_error_s == pytest.approx(12.0, abs=1.0)
    assert second.magnitude_ratio == pytest.approx(1.0, abs=0.005)


def test_positions_only_navigation():
    plan = _plan()
    t_ns, pos, _ = _fly(plan, factors=(1.0, 0.95, 1.0))
    cmp = compare_plan_to_flight(plan, t_ns, pos, None, sigma_position_m=SIGMA_POS)
    assert cmp.executed[1].magnitude_ratio == pytest.approx(0.95, abs=0.0095)


def test_deviation_streams_carry_units_and_frame():
    plan = _plan()
    cmp = _compare(plan, *_fly(plan, factors=(1.0, 0.95, 1.0)))
    stream = cmp.streams()['/plan/deviation']
    assert stream.units['deviation.position'] == 'm'
    assert stream.frame == 'lvlh'
    assert cmp.outside_box.any() and stream.columns['outside_box'].sum() == cmp.outside_box.sum()


def test_linear_plan_against_the_nonlinear_reference(capsys):
    """The same plan flown in two-body + J2 dynamics: the linearization error is what the
    comparison reports (the thesis: "a few hundred metres" at arrival for ATV)."""
    plan = _plan()
    shifted = TargetOrbit(
        plan.orbit.a_m, plan.orbit.e, float(plan.orbit.true_anomaly(plan.t1_s)[()]), plan.orbit.mu
    )
    r, v = target_state_gcrf(shifted)
    t_s = np.arange(plan.t1_s, plan.tf_s + 0.5, 10.0)
    states = propagate_relative(
        r,
        v,
        plan.x1_lvlh,
        t_s - plan.t1_s,
        impulses_t_s=plan.impulses.t_s - plan.t1_s,
        impulses_dv_lvlh=plan.impulses.dv_lvlh,
        mu=plan.orbit.mu,
    )
    cmp = compare_plan_to_flight(
        plan, plan.epoch_utc_ns + np.round(t_s * 1e9).astype(np.int64), states[:, :3], states[:, 3:]
    )
    arrival = float(np.linalg.norm(cmp.deviation_lvlh[-2, :3]))
    with capsys.disabled():
        print(
            f'\nATV plan flown in two-body + J2: {arrival:.0f} m from the plan just before the final impulse'
        )
    assert 10.0 < arrival < 2000.0
