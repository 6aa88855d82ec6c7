"""``marmotte plan``: read a guidance plan file, run its planner, write the plan with impulses."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ingest.atomic import atomic_output, refuse_overwrite_input
from replay.guidance.impulse_planning import rdv_dir, two_impulse
from replay.guidance.plan_files import GuidancePlan, read_plan
from replay.guidance.primer_vector import rdv_ind2


def make_plan(plan: GuidancePlan) -> tuple[GuidancePlan, dict[str, Any]]:
    """Run the plan's planner; returns the plan with impulses and diagnostics for the file."""
    problem = plan.problem()
    settings = plan.planner
    method = settings.get('method', 'rdv_dir')
    extra: dict[str, Any] = {}
    if method == 'two_impulse':
        impulses = two_impulse(problem)
    elif method == 'rdv_ind2':
        sol = rdv_ind2(problem)
        impulses = sol.plan
        step = max(1, sol.grid_s.size // 400)
        extra['primer'] = {
            'iterations': [
                {
                    'dates_offset_s': it.dates_s.tolist(),
                    'cost_l2_m_s': it.cost,
                    'max_primer_norm': it.max_primer,
                    'max_primer_offset_s': it.max_primer_date_s,
                }
                for it in sol.history
            ],
            'offset_s': sol.grid_s[::step].tolist(),
            'norm': sol.primer_norm[::step].tolist(),
        }
    else:
        impulses = rdv_dir(
            problem,
            int(settings.get('impulses', 100)),
            max_dv_component=settings.get('max_dv_component_m_s'),
            terminal_box=None if plan.box_lvlh is None else plan.box_lvlh[problem.state_rows],
            initial_uncertainty=None
            if plan.uncertainty_lvlh is None
            else plan.uncertainty_lvlh[problem.state_rows],
        ).significant(1e-6)
    final = impulses.final_state(problem)
    extra['check'] = {
        'final_state_lvlh': final.tolist(),
        'final_state_error_lvlh': (final - plan.xf_lvlh).tolist(),
        'impulse_count': int(impulses.t_s.size),
    }
    extra['planner_notes'] = {k: v for k, v in impulses.notes.items() if np.isscalar(v)}
    return plan.with_impulses(impulses), extra


def run(config: Path, output: Path) -> tuple[GuidancePlan, Path]:
    """Plan ``config`` into ``output`` (JSON, written atomically; never over the input)."""
    refuse_overwrite_input(output, [config])
    plan, extra = make_plan(read_plan(config))
    data = plan.as_dict() | extra
    with atomic_output(output, 'w') as handle:
        handle.write(json.dumps(data, indent=2) + '\n')
    return plan, output


__all__ = ['make_plan', 'run']
