"""Benchmark: rendezvous guidance.

1. RDV-DIR on the ATV homing case with N = 100 dates (the LP solved by HiGHS, as the planner
   does), against the same LP solved by HiGHS's dual simplex and by its interior point
   (the thesis compares simplex and interior point at N = 100), same run.
2. Propagating a plan through the Yamanaka–Ankersen transition matrix at 100,000 epochs,
   against scipy's DOP853 integration of the same linear (Tschauner–Hempel) equations with the
   impulses, evaluated at the same epochs.

Run: python tests/bench/bench_rendezvous.py [--runs 5]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=5)
    args = parser.parse_args()
    import replay.guidance.impulse_planning as planning
    from replay.guidance.plan_comparison import propagate_plan
    from tests.replay.guidance.cases import atv, tschauner_hempel_rhs

    problem = atv()
    ours, simplex, ipm = [], [], []
    original = planning.linprog
    for _ in range(args.runs):
        a = time.perf_counter()
        plan = planning.rdv_dir(problem, 100)
        ours.append(time.perf_counter() - a)
        for method, bucket in (('highs-ds', simplex), ('highs-ipm', ipm)):
            planning.linprog = lambda *p, _m=method, **k: original(*p, **{**k, 'method': _m})
            a = time.perf_counter()
            other = planning.rdv_dir(problem, 100)
            bucket.append(time.perf_counter() - a)
            planning.linprog = original
            assert abs(other.cost_l1 - plan.cost_l1) < 1e-6
    o, s, i = statistics.median(ours), statistics.median(simplex), statistics.median(ipm)
    print(
        f'RDV-DIR ATV N=100: ours {o * 1e3:.1f} ms (L1 {plan.cost_l1:.4f} m/s); HiGHS dual simplex '
        f'{s * 1e3:.1f} ms ({s / o:.2f}x ours), interior point {i * 1e3:.1f} ms ({i / o:.2f}x ours); '
        f'median of {args.runs}'
    )

    imp = plan.significant()
    t = np.linspace(problem.t1_s, problem.tf_s, 100_000)
    orbit = problem.orbit

    rhs = tschauner_hempel_rhs(orbit)

    ours, peer = [], []
    for _ in range(args.runs):
        a = time.perf_counter()
        states = propagate_plan(orbit, problem.t1_s, problem.x1_lvlh, imp, t)
        ours.append(time.perf_counter() - a)
        a = time.perf_counter()
        y = problem.x1_lvlh.copy()
        out = []
        # coast arcs between the impulses before the end (the one at t_f only changes the
        # final velocity, compared apart)
        inner = imp.t_s[imp.t_s < problem.tf_s]
        bounds = [*inner.tolist(), problem.tf_s]
        for k, (lo, hi) in enumerate(itertools.pairwise(bounds)):
            y[3:] += imp.dv_lvlh[k]
            last = hi == problem.tf_s
            inside = t[(t >= lo) & (t < hi)]
            sol = solve_ivp(
                rhs,
                (lo, hi),
                y,
                method='DOP853',
                rtol=1e-10,
                atol=1e-8,
                t_eval=np.append(inside, hi),
            )
            out.append(sol.y.T[: inside.size + (1 if last else 0)])
            y = sol.y[:, -1].copy()
        reference = np.concatenate(out)
        peer.append(time.perf_counter() - a)
    o, p = statistics.median(ours), statistics.median(peer)
    err = np.abs(states[:-1] - reference[: states.shape[0] - 1]).max()
    print(
        f'plan propagation at 100,000 epochs: ours {o * 1e3:.1f} ms, scipy DOP853 integration '
        f'{p * 1e3:.0f} ms, ratio {p / o:.2f}x (median of {args.runs}); max difference {err:.1e} m'
    )


if __name__ == '__main__':
    main()
