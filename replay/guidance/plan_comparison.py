"""Plan versus flight: a recorded relative trajectory compared with its guidance plan.

The plan is propagated with the Yamanaka–Ankersen model (the model it was made with) to the
navigation epochs; deviations are flight − plan in the target's LVLH frame. Each planned
impulse is then estimated from the data: around its planned date, the arcs before and after a
candidate epoch c are fitted together by weighted least squares (the state just before c and
the Δv at c are the unknowns; x(t) = Φ(t, c) x_c before, Φ(t, c)(x_c + B Δv) after), and the
candidate with the smallest residual is the executed epoch. An impulse at the start of the data
uses the plan's state before it as a prior; one at the very end cannot be observed. The last
fitted state, carried to the end with the remaining planned impulses, gives the predicted miss.
Events flag mis-executed impulses, deviations beyond the terminal box and a predicted miss
outside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ingest.stream import Stream, StreamSource, TimeBasis
from replay.guidance.impulse_planning import ImpulsePlan
from replay.guidance.plan_files import GuidancePlan
from replay.guidance.relative_motion import TargetOrbit, ya_propagate_lvlh, ya_transition_lvlh
from replay.shared.events import Event, Severity, intervals


def propagate_plan(
    orbit: TargetOrbit,
    t1_s: float,
    x1_lvlh: NDArray[np.float64],
    impulses: ImpulsePlan,
    t_s: ArrayLike,
) -> NDArray[np.float64]:
    """Relative LVLH states (K, 6) at times t under the linear model, impulses applied.

    An impulse at tᵢ is in the state at every t ≥ tᵢ.
    """
    t = np.asarray(t_s, dtype=np.float64)
    if impulses.t_s.size:
        phi_i = ya_transition_lvlh(orbit, impulses.t_s, t1_s)
        # Each impulse as a change of the initial state: Φ(tᵢ, t1)⁻¹ B Δvᵢ.
        kicks = np.linalg.solve(
            phi_i,
            np.concatenate([np.zeros((impulses.t_s.size, 3)), impulses.dv_lvlh], axis=1)[..., None],
        )[..., 0]
        applied = t[:, None] >= impulses.t_s[None, :] - 1e-9
        x0 = x1_lvlh[None, :] + applied.astype(float) @ kicks
    else:
        x0 = np.broadcast_to(x1_lvlh, (t.size, 6))
    return ya_propagate_lvlh(orbit, x0, t, t1_s)


@dataclass(frozen=True)
class ExecutedImpulse:
    """A planned impulse and what the data say was executed.

    Attributes:
        planned_t_s: Planned date, s after the plan's epoch.
        planned_dv_lvlh: Planned Δv, LVLH m/s.
        estimated_t_s: Executed date (the best-fitting candidate), s; NaN if unobservable.
        estimated_dv_lvlh: Executed Δv, LVLH m/s (NaN if unobservable).
        sigma_dv_lvlh: Its formal 1σ, m/s.
        residual_rms: Normalized RMS of the fit (1 for a fit at the noise level).
    """

    planned_t_s: float
    planned_dv_lvlh: NDArray[np.float64]
    estimated_t_s: float
    estimated_dv_lvlh: NDArray[np.float64]
    sigma_dv_lvlh: NDArray[np.float64]
    residual_rms: float

    @property
    def observed(self) -> bool:
        """Whether the data constrain this impulse."""
        return bool(np.isfinite(self.estimated_t_s))

    @property
    def magnitude_ratio(self) -> float:
        """‖executed‖ / ‖planned‖ (0.95 for a 5 % under-burn)."""
        return float(np.linalg.norm(self.estimated_dv_lvlh) / np.linalg.norm(self.planned_dv_lvlh))

    @property
    def direction_error_rad(self) -> float:
        """Angle between executed and planned Δv, rad."""
        a, b = self.estimated_dv_lvlh, self.planned_dv_lvlh
        return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))

    @property
    def epoch_error_s(self) -> float:
        """Executed − planned date, s."""
        return self.estimated_t_s - self.planned_t_s


@dataclass(frozen=True)
class PlanComparison:
    """The comparison of a flight with its plan (arrays over the K navigation epochs).

    Attributes:
        t_utc_ns: Navigation epochs, UTC int64 ns.
        t_s: The same, s after the plan's epoch.
        planned_lvlh: Plan states, (K, 6) m and m/s.
        flown_lvlh: Navigation states, (K, 6) (NaN velocity when only positions were given).
        deviation_lvlh: Flown − planned, (K, 6).
        executed: The planned impulses as estimated from the data.
        predicted_final_lvlh: The state the flight will reach at the plan's end, (6,).
        predicted_miss_lvlh: Predicted final − planned final, (6,).
        outside_box: Epochs where a component of the deviation exceeds the terminal box.
        events: What departs from the plan.
    """

    t_utc_ns: NDArray[np.int64]
    t_s: NDArray[np.float64]
    planned_lvlh: NDArray[np.float64]
    flown_lvlh: NDArray[np.float64]
    deviation_lvlh: NDArray[np.float64]
    executed: list[ExecutedImpulse]
    predicted_final_lvlh: NDArray[np.float64]
    predicted_miss_lvlh: NDArray[np.float64]
    outside_box: NDArray[np.bool_]
    events: list[Event] = field(default_factory=list)

    def streams(self, source_path: str = 'plan_comparison') -> dict[str, Stream]:
        """Deviation and plan as streams (for the report and the console)."""
        from pathlib import Path

        src = StreamSource(
            Path(source_path), 'derived', '/plan/deviation', 'marmotte/PlanDeviation', 'none'
        )
        cols = {
            'deviation.position': self.deviation_lvlh[:, :3],
            'deviation.velocity': self.deviation_lvlh[:, 3:],
            'planned.position': self.planned_lvlh[:, :3],
            'planned.velocity': self.planned_lvlh[:, 3:],
            'outside_box': self.outside_box,
        }
        units = {k: ('m' if 'position' in k else 'm/s') for k in cols if k != 'outside_box'}
        return {
            '/plan/deviation': Stream.from_columns(
                '/plan/deviation',
                self.t_utc_ns,
                cols,
                src,
                time_basis=TimeBasis.LOG,
                units=units,
                frame='lvlh',
            )
        }


def _fit_impulse(
    orbit: TargetOrbit,
    t: NDArray[np.float64],
    meas: NDArray[np.float64],
    weights: NDArray[np.float64],
    candidate: float,
    prior: NDArray[np.float64] | None,
    prior_weights: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Weighted least squares of [x_c (6), Δv (3)] with the impulse at ``candidate``.

    Returns (weighted residual sum of squares, solution (9,), its covariance (9, 9)).
    """
    phi = ya_transition_lvlh(orbit, t, candidate)  # (K, 6, 6)
    design = np.zeros((t.size, 6, 9))
    design[:, :, :6] = phi
    after = t >= candidate - 1e-9
    design[after, :, 6:] = phi[after][:, :, 3:]
    ok = np.isfinite(meas)
    rows = design[ok] * weights[ok][:, None]
    rhs = meas[ok] * weights[ok]
    if prior is not None:
        rows = np.vstack([rows, np.hstack([np.diag(prior_weights), np.zeros((6, 3))])])
        rhs = np.concatenate([rhs, prior * prior_weights])
    sol, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    res = rows @ sol - rhs
    cov = np.linalg.pinv(rows.T @ rows)
    return float(res @ res), sol, cov


def compare_plan_to_flight(
    plan: GuidancePlan,
    t_utc_ns: ArrayLike,
    position_lvlh: ArrayLike,
    velocity_lvlh: ArrayLike | None = None,
    *,
    sigma_position_m: float = 1.0,
    sigma_velocity_m_s: float = 0.01,
    search_s: float = 30.0,
    arc_s: float = 900.0,
    misexecution_fraction: float = 0.02,
    misexecution_angle_rad: float = np.radians(2.0),
) -> PlanComparison:
    """Compare navigation data with a plan that has impulses.

    Args:
        plan: The guidance plan (with impulses).
        t_utc_ns: Navigation epochs, UTC int64 ns, increasing.
        position_lvlh: Relative positions in the target's LVLH frame, (K, 3) m.
        velocity_lvlh: Relative velocities (rotating frame), (K, 3) m/s, if navigated.
        sigma_position_m: Navigation 1σ per position component.
        sigma_velocity_m_s: Navigation 1σ per velocity component.
        search_s: Executed dates are searched within ± this of the planned ones.
        arc_s: Length of data used on each side of an impulse, at most (s).
        misexecution_fraction: Relative magnitude error above which an impulse is reported.
        misexecution_angle_rad: Direction error above which an impulse is reported.

    Returns:
        The comparison, with its events.
    """
    if plan.impulses is None:
        msg = 'plan comparison: the plan has no impulses (run marmotte plan first)'
        raise ValueError(msg)
    t_ns = np.asarray(t_utc_ns, dtype=np.int64)
    t = plan.offset_s(t_ns)
    pos = np.asarray(position_lvlh, dtype=np.float64)
    vel = np.full_like(pos, np.nan) if velocity_lvlh is None else np.asarray(velocity_lvlh, float)
    flown = np.concatenate([pos, vel], axis=1)
    imp = plan.impulses
    planned = propagate_plan(plan.orbit, plan.t1_s, plan.x1_lvlh, imp, t)
    deviation = flown - planned
    weights_row = np.array([1 / sigma_position_m] * 3 + [1 / sigma_velocity_m_s] * 3)
    weights = np.broadcast_to(weights_row, flown.shape)

    executed: list[ExecutedImpulse] = []
    last_state: tuple[float, NDArray[np.float64]] | None = None
    for i, (ti, dvi) in enumerate(zip(imp.t_s, imp.dv_lvlh, strict=True)):
        prev_t = imp.t_s[i - 1] if i > 0 else -np.inf
        next_t = imp.t_s[i + 1] if i + 1 < imp.t_s.size else np.inf
        lo = max(prev_t + search_s, ti - arc_s)
        hi = min(next_t - search_s, ti + arc_s)
        sel = (t >= lo) & (t <= hi)
        after_data = np.any(t[sel] > ti + search_s)
        if not after_data:
            executed.append(
                ExecutedImpulse(
                    float(ti), dvi, np.nan, np.full(3, np.nan), np.full(3, np.nan), np.nan
                )
            )
            continue
        before_data = np.any(t[sel] < ti - search_s)
        # Without data before the impulse the plan's state before it is the prior (the
        # navigation's initial state at the start of the transfer).
        prior = None
        if not before_data:
            prior = propagate_plan(
                plan.orbit,
                plan.t1_s,
                plan.x1_lvlh,
                ImpulsePlan(imp.t_s[:i], imp.dv_lvlh[:i], 'x'),
                [ti],
            )[0]
        cand = np.unique(np.concatenate([t[sel & (np.abs(t - ti) <= search_s)], [ti]]))
        if not before_data:
            cand = cand[cand >= ti - 1e-9][:1] if cand.size else np.array([ti])
        best = None
        for c in cand:
            fit = _fit_impulse(
                plan.orbit, t[sel], flown[sel], weights[sel], float(c), prior, weights_row
            )
            if best is None or fit[0] < best[1][0]:
                best = (float(c), fit)
        c, (ssr, sol, cov) = best
        n_obs = int(np.isfinite(flown[sel]).sum())
        executed.append(
            ExecutedImpulse(
                float(ti),
                dvi,
                c,
                sol[6:],
                np.sqrt(np.diag(cov)[6:]),
                float(np.sqrt(ssr / max(n_obs - 9, 1))),
            )
        )
        last_state = (c, sol[:6] + np.concatenate([np.zeros(3), sol[6:]]))
    # Predicted end: the last fitted state, carried on with the impulses still to come.
    if last_state is None:
        # No impulse observed: the whole record is one coast arc; its state at its end.
        c0 = float(t[-1])
        _, sol, _ = _fit_impulse(plan.orbit, t, flown, weights, c0 + 1.0, None, weights_row)
        last_state = (c0 + 1.0, sol[:6])
    c_last, x_last = last_state
    remaining = imp.t_s > c_last + 1e-9
    rest = ImpulsePlan(imp.t_s[remaining], imp.dv_lvlh[remaining], 'remaining')
    predicted_final = propagate_plan(plan.orbit, c_last, x_last, rest, [plan.tf_s])[0]
    miss = predicted_final - plan.xf_lvlh

    outside = np.zeros(t.size, dtype=bool)
    events: list[Event] = []
    if plan.box_lvlh is not None:
        with np.errstate(invalid='ignore'):
            outside = np.any(np.abs(deviation) > plan.box_lvlh[None, :], axis=1)
        for a, b in intervals(outside):
            worst = np.nanmax(np.abs(deviation[a : b + 1, :3]))
            events.append(
                Event(
                    'plan_deviation',
                    int(t_ns[a]),
                    int(t_ns[b]),
                    Severity.WARNING,
                    ('relative_navigation',),
                    f'deviation from the plan beyond the terminal box, up to {worst:.1f} m in position',
                    {'max_position_deviation_m': float(worst)},
                )
            )
        if np.any(np.abs(miss) > plan.box_lvlh):
            events.append(
                Event(
                    'predicted_miss',
                    int(t_ns[-1]),
                    int(t_ns[-1]),
                    Severity.ALARM,
                    ('relative_navigation',),
                    f'predicted arrival outside the terminal box: miss {np.round(miss[:3], 1).tolist()} m, {np.round(miss[3:], 4).tolist()} m/s',
                    {'miss_lvlh': miss.tolist()},
                )
            )
    for k, ex in enumerate(executed):
        if not ex.observed:
            continue
        bad_mag = abs(ex.magnitude_ratio - 1) > misexecution_fraction
        bad_dir = ex.direction_error_rad > misexecution_angle_rad
        if bad_mag or bad_dir:
            when = plan.epoch_utc_ns + round(ex.estimated_t_s * 1e9)
            events.append(
                Event(
                    'impulse_misexecuted',
                    int(when),
                    int(when),
                    Severity.ALARM,
                    ('relative_navigation',),
                    f'impulse {k + 1}: executed {ex.magnitude_ratio * 100:.1f} % of the planned '
                    f'{np.linalg.norm(ex.planned_dv_lvlh):.4f} m/s, {np.degrees(ex.direction_error_rad):.2f}° off, '
                    f'{ex.epoch_error_s:+.1f} s from the planned date',
                    {
                        'impulse': k + 1,
                        'magnitude_ratio': ex.magnitude_ratio,
                        'direction_error_rad': ex.direction_error_rad,
                        'epoch_error_s': ex.epoch_error_s,
                    },
                )
            )
    events.sort(key=lambda e: e.start_ns)
    return PlanComparison(
        t_ns, t, planned, flown, deviation, executed, predicted_final, miss, outside, events
    )


__all__ = ['ExecutedImpulse', 'PlanComparison', 'compare_plan_to_flight', 'propagate_plan']
