"""The flown attitude against an attitude timeline, leg by leg and slew by slew.

For each leg and slew of the prediction's timeline: the error's RMS and maximum over its epochs
(deg); after each slew, the **settling time** — from the slew's planned end to the first epoch
from which the error stays within the pointing requirement (``[events] pointing_error_deg``)
until the leg ends. A leg whose error never settles within the requirement is a
``transition_missed`` event (the mode was never reached, or was reached so late that the leg
never flew as planned): an alarm naming the leg, the planned transition and how far the
attitude stayed from it.

Each slew that turns by more than twice the requirement is also **dated** on the data: the
transition is shifted by τ (the incoming leg starting τ later, its slew recomputed from the
outgoing attitude at the shifted start) and τ is the shift that brings the planned attitude
closest (RMS angle) to the flown one over the epochs around it — a 2 s grid over ±120 s, then
golden-section search to 10 ms. A slew started more than ``[events] transition_late_s`` off
its plan is a ``late_transition`` event (a warning; negative when early).

Each slew is also **checked against its limits** on the flown rates (the gyro corrected by the
smoothed bias at the slew's start, held through it: ``replay.analysis.body_rates``), over
its dated span: the rate averaged over
``AVERAGE_S`` (its peak magnitude) and the acceleration between two such averages against the
slew's ``max_rate`` and ``max_accel``. The yardstick is the limit plus ``SCALE_MARGIN`` (a
gyro scale-factor budget) plus three times the averages' noise, measured on the same readings
(the spread of successive differences), so a slew flown at its limit stays quiet and one flown
beyond is a ``slew_limit`` event (a warning naming the slew, the peak and the limit).
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np

from replay.analysis.body_rates import body_rates
from replay.prediction.attitude_timeline import AttitudeTimeline, Leg, Transition
from replay.shared.events import Event, Severity

if TYPE_CHECKING:
    from replay.analysis.replay_types import ReplayResult


def _settling_s(t_ns: np.ndarray, angle: np.ndarray, limit: float, from_ns: int) -> float | None:
    """Seconds from ``from_ns`` to the first epoch after which ``angle`` stays ≤ ``limit``."""
    if angle.size == 0:
        return None
    outside = np.flatnonzero(angle > limit)
    if outside.size == 0:
        return max(0.0, (int(t_ns[0]) - from_ns) * 1e-9)
    last = outside[-1]
    if last + 1 >= t_ns.size:
        return None  # still outside at the leg's end
    return max(0.0, (int(t_ns[last + 1]) - from_ns) * 1e-9)


#: How far before and after its planned start a transition is looked for, s.
SEARCH_S = 120.0
_GRID_S = 2.0
_GOLDEN = (np.sqrt(5) - 1) / 2


def _shift_cost(res: ReplayResult, timeline: AttitudeTimeline, k: int, rows: np.ndarray):
    """RMS angle between the flown attitude and the plan with transition ``k`` shifted by τ s."""
    t = res.fi.t_ns[rows]
    flown = res.smoothed.q[rows]

    def cost(tau_s: float) -> float:
        legs = list(timeline.legs)
        into = legs[k + 1]
        legs[k + 1] = Leg(into.name, into.start_ns + round(tau_s * 1e9), into.provider)
        try:
            shifted = AttitudeTimeline(legs, timeline.rule)
        except ValueError:
            return np.inf
        q = shifted.attitude(t).body_from_gcrf_xyzw
        dots = np.abs(np.einsum('ij,ij->i', q, flown))
        return float(np.sqrt(np.mean((2 * np.arccos(np.clip(dots, -1.0, 1.0))) ** 2)))

    return cost


def transition_delay_s(res: ReplayResult, timeline: AttitudeTimeline, k: int) -> float | None:
    """How late (s, negative: early) transition ``k`` started on the data; None if unobservable."""
    tr = timeline.transitions[k]
    limit = np.radians(res.inputs.events['pointing_error_deg'])
    lo = max(tr.start_ns - round(SEARCH_S * 1e9), timeline.transitions[k - 1].end_ns if k else 0)
    nxt = timeline.transitions[k + 1].start_ns if k + 1 < len(timeline.transitions) else None
    hi = (
        tr.end_ns + round(SEARCH_S * 1e9)
        if nxt is None
        else min(tr.end_ns + round(SEARCH_S * 1e9), nxt)
    )
    t = res.fi.t_ns
    rows = np.flatnonzero((t >= lo) & (t <= hi))
    if tr.angle < 2 * limit or rows.size < 10:
        return None
    rows = rows[:: max(1, rows.size // 2000)]
    cost = _shift_cost(res, timeline, k, rows)
    grid = np.arange(-SEARCH_S, SEARCH_S + _GRID_S, _GRID_S)
    best = float(grid[int(np.argmin([cost(x) for x in grid]))])
    a, b = best - _GRID_S, best + _GRID_S
    while b - a > 0.01:
        c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        a, b = (a, d) if cost(c) < cost(d) else (c, b)
    return round((a + b) / 2, 3)


def leg_comparison(res: ReplayResult) -> list[dict[str, Any]]:
    """Per leg and slew: its planned span, epochs, RMS and max error (deg), settling time (s).

    The settling time is given for a leg after a slew (``None`` if it never settles).
    """
    timeline = res.predictor
    cmp = res.comparisons.get('prediction')
    if not isinstance(timeline, AttitudeTimeline) or cmp is None:
        return []
    limit = np.radians(res.inputs.events['pointing_error_deg'])
    seg = timeline.segment(cmp.t_ns)
    angle = cmp.angle
    edges = timeline.edges_ns
    out = []
    for k, name in enumerate(timeline.names):
        rows = np.flatnonzero(seg == k)
        a = angle[rows]
        row: dict[str, Any] = {
            'name': name, 'kind': 'slew' if k % 2 else 'leg', 'start_ns': int(edges[k]),
            'end_ns': int(edges[k + 1]) if k + 1 < len(edges) else None, 'epochs': int(rows.size),
            'rms_deg': float(np.degrees(np.sqrt(np.mean(a**2)))) if a.size else None,
            'max_deg': float(np.degrees(a.max())) if a.size else None,
        }  # fmt: skip
        if timeline.modes[k] is not None:
            row['mode'] = timeline.modes[k]
        if k % 2 == 0 and k > 0:
            row['settling_s'] = _settling_s(cmp.t_ns[rows], a, limit, int(edges[k]))
        if k % 2:
            row['delay_s'] = transition_delay_s(res, timeline, k // 2)
        out.append(row)
    return out


def transition_events(res: ReplayResult, legs: list[dict[str, Any]]) -> list[Event]:
    """``late_transition`` and ``transition_missed`` events (see the module)."""
    events = []
    limit_deg = res.inputs.events['pointing_error_deg']
    late = res.inputs.events['transition_late_s']
    for slew in legs:
        delay = slew.get('delay_s')
        if slew['kind'] != 'slew' or delay is None or abs(delay) <= late:
            continue
        when = slew['start_ns'] + round(delay * 1e9)
        events.append(
            Event(
                'late_transition', when, when, Severity.WARNING, ('reconstructed', 'predicted'),
                f'{slew["name"]} started {abs(delay):.1f} s {"late" if delay > 0 else "early"} '
                f'(threshold {late:g} s)',
                {'delay_s': delay, 'planned_ns': slew['start_ns']},
            )
        )  # fmt: skip
    for prev, leg in itertools.pairwise(legs):
        if leg['kind'] != 'leg' or leg['epochs'] == 0 or leg.get('settling_s', 0.0) is not None:
            continue
        end = leg['end_ns'] if leg['end_ns'] is not None else int(res.fi.t_ns[-1])
        events.append(
            Event(
                'transition_missed', leg['start_ns'], min(end, int(res.fi.t_ns[-1])), Severity.ALARM,
                ('reconstructed', 'predicted'),
                f'leg {leg["name"]!r} never reached after {prev["name"]}: the attitude stayed up to '
                f'{leg["max_deg"]:.3f}° from it (requirement {limit_deg}°)',
                {'leg': leg['name'], 'max_deg': leg['max_deg'], 'rms_deg': leg['rms_deg']},
            )
        )  # fmt: skip
    return events


#: The window the flown rate is averaged over before its peak and its acceleration are taken, s.
AVERAGE_S = 2.0
#: A slew's limits are exceeded beyond this fraction (the gyro's scale-factor budget) + 3σ.
SCALE_MARGIN = 0.01


def _moving_average(x: np.ndarray, n: int) -> np.ndarray:
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    return (c[n:] - c[:-n]) / n


def averaged_peaks(w: np.ndarray, dt: float, n: int) -> tuple[float, float]:
    """Peak rate and acceleration of body rates ``w`` (rad/s, step ``dt`` s), ``n``-averaged."""
    avg = _moving_average(w, n)
    acc = np.linalg.norm(avg[n:] - avg[:-n], axis=1) / (n * dt)
    return float(np.linalg.norm(avg, axis=1).max()), float(acc.max())


def slew_peaks(res: ReplayResult, tr: Transition, delay_s: float | None) -> dict[str, float] | None:
    """The flown slew's peak rate (rad/s) and acceleration (rad/s²), their 3σ noise, and the plan's.

    Over the slew's span shifted by its dated delay (the plan's peaks over its own span, the
    same way); ``None`` with too few epochs. The plan's own peaks may exceed the limits: a
    rest-to-rest slew out of a rotating leg steps the rate at its start.
    """
    shift = round((delay_s or 0.0) * 1e9)
    t = res.fi.t_ns
    k = np.flatnonzero((t >= tr.start_ns + shift) & (t <= tr.end_ns + shift))
    dt = float(np.median(np.diff(t))) * 1e-9 if t.size > 1 else 0.0
    n = max(1, round(AVERAGE_S / dt)) if dt > 0 else 1
    if k.size < 3 * n + 2:
        return None
    w = body_rates(res, k, held_at=int(k[0]))  # the bias of the slew's start, held through it
    # one reading's noise from successive differences (robust: the median absolute deviation)
    d = np.diff(w, axis=0)
    noise = float(np.max(1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0))) / np.sqrt(2)
    rate, accel = averaged_peaks(w, dt, n)
    planned = res.predictor.attitude(t[k] - shift).omega_body
    plan_rate, plan_accel = averaged_peaks(planned, dt, n)
    return {
        'rate': rate,
        'accel': accel,
        'rate_3sigma': 3 * noise / np.sqrt(n),
        'accel_3sigma': 3 * np.sqrt(2) * noise / np.sqrt(n) / (n * dt),
        'planned_rate': plan_rate,
        'planned_accel': plan_accel,
    }


def slew_limit_events(res: ReplayResult, legs: list[dict[str, Any]]) -> list[Event]:
    """``slew_limit`` events: slews flown beyond their rate or acceleration limit (see the module)."""
    timeline = res.predictor
    if not isinstance(timeline, AttitudeTimeline):
        return []
    rule = timeline.rule
    slews = [g for g in legs if g['kind'] == 'slew']
    events = []
    for tr, row in zip(timeline.transitions, slews, strict=True):
        peaks = slew_peaks(res, tr, row.get('delay_s'))
        if peaks is None:
            continue
        row['peak_rate_deg_s'] = float(np.degrees(peaks['rate']))
        row['peak_accel_deg_s2'] = float(np.degrees(peaks['accel']))
        over = []
        for what, unit, limit, sigma in (
            ('rate', '°/s', max(rule.max_rate, peaks['planned_rate']), peaks['rate_3sigma']),
            ('accel', '°/s²', max(rule.max_accel, peaks['planned_accel']), peaks['accel_3sigma']),
        ):
            if peaks[what] > limit * (1 + SCALE_MARGIN) + sigma:
                name = 'rate' if what == 'rate' else 'acceleration'
                over.append(
                    f'{name} {np.degrees(peaks[what]):.3f}{unit} against its limit '
                    f'{np.degrees(limit):.3f}{unit} (± {np.degrees(sigma):.3f} noise, 3σ)'
                )
        if over:
            start = tr.start_ns + round((row.get('delay_s') or 0.0) * 1e9)
            events.append(
                Event(
                    'slew_limit', start, start + (tr.end_ns - tr.start_ns), Severity.WARNING,
                    ('reconstructed', 'predicted'), f'{tr.name} flown beyond its limits: ' + '; '.join(over),
                    {'peak_rate_deg_s': row['peak_rate_deg_s'], 'peak_accel_deg_s2': row['peak_accel_deg_s2'],
                     'max_rate_deg_s': float(np.degrees(rule.max_rate)),
                     'max_accel_deg_s2': float(np.degrees(rule.max_accel))},
                )
            )  # fmt: skip
    return events


__all__ = [
    'AVERAGE_S',
    'SCALE_MARGIN',
    'averaged_peaks',
    'leg_comparison',
    'slew_limit_events',
    'slew_peaks',
    'transition_events',
]
