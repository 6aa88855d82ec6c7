"""The flown attitude against an attitude timeline, leg by leg and slew by slew.

For each leg and slew of the prediction's timeline: the error's RMS and maximum over its epochs
(deg); after each slew, the **settling time** — from the slew's planned end to the first epoch
from which the error stays within the pointing requirement (``[events] pointing_error_deg``)
until the leg ends. A leg whose error never settles within the requirement is a
``transition_missed`` event (the mode was never reached, or was reached so late that the leg
never flew as planned): an alarm naming the leg, the planned transition and how far the
attitude stayed from it.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np

from replay.prediction.attitude_timeline import AttitudeTimeline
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
    edges = [timeline.legs[0].start_ns]
    for tr in timeline.transitions:
        edges += [tr.start_ns, tr.end_ns]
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
        if k % 2 == 0 and k > 0:
            row['settling_s'] = _settling_s(cmp.t_ns[rows], a, limit, int(edges[k]))
        out.append(row)
    return out


def transition_events(res: ReplayResult, legs: list[dict[str, Any]]) -> list[Event]:
    """``transition_missed`` for every leg after a slew that never settles (see the module)."""
    events = []
    limit_deg = res.inputs.events['pointing_error_deg']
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


__all__ = ['leg_comparison', 'transition_events']
