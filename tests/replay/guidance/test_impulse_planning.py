"""Planners against the thesis's chapter-8 tables (and the notes' independent checks)."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from replay.guidance.impulse_planning import TransferProblem, rdv_dir, two_impulse
from replay.guidance.primer_vector import rdv_ind2
from replay.guidance.relative_motion import TargetOrbit
from tests.replay.guidance.cases import atv, carter, prisma, simbol_x


@pytest.mark.parametrize(
    ('case', 'cost_l2', 'count'), [('A', 0.2667, 4), ('B', 2.1771, 3), ('C', 0.1059, 4)]
)
def test_carter_cases_by_primer_vector_iteration(case, cost_l2, count, capsys):
    problem = carter(case)
    sol = rdv_ind2(problem)
    plan = sol.plan
    with capsys.disabled():
        print(
            f'\nCarter-{case}: L2 {plan.cost_l2:.5f} (thesis {cost_l2}), {plan.t_s.size} impulses at '
            f'{np.round(plan.t_s, 4).tolist()}, max primer {sol.primer_norm.max():.6f}, {len(sol.history)} iterations'
        )
    assert plan.cost_l2 == pytest.approx(cost_l2, rel=2e-3)
    # significant impulses only: the iteration can leave a vanishing one (2.2e-9 on Carter-C,
    # 4e-8 of its largest). Carter-C's optimum is degenerate (two to four impulses cost within
    # 0.2 %, the thesis's L4730): there the count is bounded, not fixed.
    significant = plan.significant().t_s.size
    if case == 'C':
        assert 2 <= significant <= count
    else:
        assert significant == count
    # Lawden/Carter: the primer norm stays ≤ 1 over the transfer at the optimum, and the
    # plan meets the boundary conditions.
    assert sol.primer_norm.max() <= 1 + 1e-3
    # the boundary conditions, to the solver's own residual: the NNLS miss it reports (taken
    # from the impulse-effect columns) bounds the propagated final state's (taken from the
    # transition matrices), up to the rounding of either (1e-12 of the free-drift miss)
    miss = np.linalg.norm(problem.free_drift_miss())
    assert plan.notes['boundary_miss'] <= 1e-8 * miss
    reached = np.max(np.abs(plan.final_state(problem) - problem.xf_lvlh))
    assert reached <= plan.notes['boundary_miss'] * (1 + 1e-6) + 1e-12 * miss
    # impulses along the primer where its norm is one
    for t, dv in zip(plan.t_s, plan.dv_lvlh, strict=True):
        k = int(np.argmin(np.abs(sol.grid_s - t)))
        p = sol.primer[k]
        assert np.linalg.norm(p) == pytest.approx(1.0, abs=2e-3)
        assert np.degrees(np.arccos(np.clip(p @ dv[[0, 2]] / np.linalg.norm(dv), -1, 1))) < 1.0


def test_carter_b_history_decreases_to_the_optimum():
    sol = rdv_ind2(carter('B'))
    costs = [it.cost for it in sol.history]
    assert sol.history[0].dates_s.size == 2  # starts from the two ends
    assert all(b <= a * (1 + 1e-6) for a, b in itertools.pairwise(costs))
    assert sol.history[-1].max_primer <= 1 + 1e-4


def test_dual_cost_equals_the_plan_cost():
    """Strong duality: λᵀb (Carter's CNS6) equals Σ‖Δv‖ at the optimum."""
    sol = rdv_ind2(carter('A'))
    b = carter('A').free_drift_miss()
    assert sol.multiplier @ b == pytest.approx(sol.plan.cost_l2, rel=1e-4)


@pytest.mark.parametrize(('n', 'cost_l1'), [(5, 0.1043), (20, 0.1029), (100, 0.1026)])
def test_prisma_b_rdv_dir_to_four_digits(n, cost_l1):
    plan = rdv_dir(prisma('B'), n)
    assert round(plan.cost_l1, 4) == cost_l1
    assert np.allclose(plan.final_state(prisma('B')), prisma('B').xf_lvlh, atol=1e-6)


def test_prisma_b_n100_plan_has_three_impulses_and_a_long_drift():
    plan = rdv_dir(prisma('B'), 100).significant()
    assert plan.t_s.size == 3
    assert plan.t_s[-1] - plan.t_s[1] == pytest.approx(61_400, abs=800)


def test_prisma_indirect_structure():
    b = rdv_ind2(prisma('B')).plan
    a = rdv_ind2(prisma('A')).plan
    assert (b.t_s.size, a.t_s.size) == (3, 4)
    assert b.cost_l1 == pytest.approx(0.1058, abs=2e-4)
    assert a.cost_l2 == pytest.approx(0.0966, abs=2e-4)
    # "27 %" is the L1 gain over the two-impulse plan
    gain = 1 - b.cost_l1 / two_impulse(prisma('B')).cost_l1
    assert gain == pytest.approx(0.27, abs=0.01)


def test_atv_direct_and_indirect(capsys):
    direct = rdv_dir(atv(), 100)
    indirect = rdv_ind2(atv()).plan
    with capsys.disabled():
        print(
            f'\nATV: RDV-DIR N=100 L1 {direct.cost_l1:.4f} (thesis 11.4470), '
            f'{direct.significant().t_s.size} impulses; RDV-IND2 L2 {indirect.cost_l2:.4f} (thesis 9.7172), '
            f'{indirect.t_s.size} impulses'
        )
    assert direct.cost_l1 == pytest.approx(11.4470, rel=5e-3)
    assert indirect.cost_l2 == pytest.approx(9.7172, rel=5e-3)
    assert direct.significant().t_s.size == 3
    assert indirect.t_s.size == 2


def test_atv_two_impulse_is_the_indirect_optimum():
    two = two_impulse(atv())
    assert np.allclose(two.dv_lvlh[:, [0, 2]], [[1.6331, 4.5394], [1.5399, 4.6033]], atol=2e-3)
    assert two.cost_l2 == pytest.approx(rdv_ind2(atv()).plan.cost_l2, rel=1e-6)


def test_simbol_x_high_eccentricity_two_impulse():
    problem = simbol_x()
    two = two_impulse(problem)
    assert two.cost_l1 == pytest.approx(1.7912, abs=2e-4)
    assert two.cost_l2 == pytest.approx(1.3211, abs=2e-4)
    lp = rdv_dir(problem, 20).significant()
    assert lp.t_s.size == 2 and lp.cost_l1 == pytest.approx(1.7912, abs=2e-4)


def test_two_impulse_singular_case_is_reported():
    # e = 0 over one whole period: Φ12 is singular, a radial offset cannot be removed.
    with pytest.raises(ValueError, match='singular'):
        two_impulse(carter('B'))


def test_component_bounds_and_terminal_box():
    problem = atv()
    capped = rdv_dir(problem, 50, max_dv_component=3.0)
    assert np.abs(capped.dv_lvlh).max() <= 3.0 + 1e-9
    assert capped.cost_l1 >= rdv_dir(problem, 50).cost_l1 - 1e-9
    box = np.array([40.0, 40.0, 0.04, 0.04])
    relaxed = rdv_dir(problem, 50, terminal_box=box)
    final = relaxed.final_state(problem)[problem.state_rows]
    assert np.all(np.abs(final - problem.xf_lvlh[problem.state_rows]) <= box + 1e-6)
    assert relaxed.cost_l1 < rdv_dir(problem, 50).cost_l1


def _worst_box_ratio(plan, problem, semi_axes, box, u):
    """Largest |miss|/box over initial states x₁ + P_u u (the final state is affine in x₁)."""
    rows = problem.state_rows
    nominal_miss = plan.final_state(problem)[rows] - problem.xf_lvlh[rows]
    phi = problem.transition([problem.tf_s])[0][np.ix_(rows, rows)]
    miss = nominal_miss[None, :] + (u * semi_axes) @ phi.T
    return float(np.max(np.abs(miss) / box))


def test_robust_plan_keeps_every_dispersed_arrival_in_the_box():
    """ATV with the thesis's box (40 m, 0.04 m/s). Its ellipsoid P_u = [2, 2, 0.002, 0.002],
    read as semi-axes of an open-loop uncertainty, drifts 40.06 m along track by itself (no
    plan can absorb it), so half of it is used here."""
    problem = atv()
    box = np.array([40.0, 40.0, 0.04, 0.04])
    semi_axes = np.array([1.0, 1.0, 0.001, 0.001])
    robust = rdv_dir(problem, 50, terminal_box=box, initial_uncertainty=semi_axes)
    relaxed = rdv_dir(problem, 50, terminal_box=box)
    nominal = rdv_dir(problem, 50)
    # the thesis's ordering (Fig. 8.13): nominal > robust > relaxed
    assert nominal.cost_l1 > robust.cost_l1 > relaxed.cost_l1
    rng = np.random.default_rng(0)
    u = rng.normal(size=(2000, 4))
    u /= np.linalg.norm(u, axis=1, keepdims=True)  # the ellipsoid's surface: the worst cases
    assert _worst_box_ratio(robust, problem, semi_axes, box, u) <= 1 + 1e-6
    # the relaxed plan sits on the box's boundary: dispersed arrivals leave it
    assert _worst_box_ratio(relaxed, problem, semi_axes, box, u) > 1.05


def test_infeasible_box_with_large_uncertainty_is_an_error():
    with pytest.raises(ValueError, match='exceeds the terminal box'):
        rdv_dir(
            atv(),
            20,
            terminal_box=[1.0, 1.0, 1e-3, 1e-3],
            initial_uncertainty=[50.0, 50.0, 0.05, 0.05],
        )


def test_rdv_dir_n100_is_fast():
    start = time.perf_counter()
    rdv_dir(atv(), 100)
    assert (
        time.perf_counter() - start < 2.0
    )  # the benchmark quotes the figure; this guards regressions


def test_planners_reject_reversed_dates():
    with pytest.raises(ValueError, match='end date after the start'):
        TransferProblem(TargetOrbit(7e6, 0.0), 10.0, 5.0, np.zeros(6), np.zeros(6))
