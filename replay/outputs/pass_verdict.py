"""What a replay found, in a few sentences: the verdict at the top of the report.

Each line states a finding with its number and the yardstick it is judged by:

- the events, by severity;
- against the truth (a simulated pass): whether the smoothed attitude is consistent with its own
  3σ (a consistent smoother has 99.7 % of epochs inside its 3σ ellipsoid; below 97 % it is
  overconfident or biased);
- against the prediction and the onboard estimate: the error against the pointing requirement
  (``[events] pointing_error_deg``), not against the smoother's covariance, which says nothing
  of another estimate's error;
- the gyro bias at the start and the end, with its final 3σ;
- the data lost while reading the pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Below this fraction of epochs inside the smoother's 3σ ellipsoid the truth says "inconsistent".
CONSISTENT_INSIDE = 0.97
_SEVERITIES = ('alarm', 'warning', 'info')


def _events_line(events: list[dict[str, Any]]) -> tuple[str, str]:
    counts = {s: sum(1 for e in events if e['severity'] == s) for s in _SEVERITIES}
    if not events:
        return 'ok', "No event above the mission's thresholds."
    parts = [f'{n} {s}{"s" if n > 1 else ""}' for s, n in counts.items() if n]
    worst = next(s for s in _SEVERITIES if counts[s])
    kinds = sorted({e['kind'] for e in events if e['severity'] == worst})
    return worst, f'Events: {", ".join(parts)} (the worst: {", ".join(kinds)}).'


def _truth_line(c: dict[str, Any]) -> tuple[str, str]:
    inside = c['inside_3sigma']
    rms = c['angle_deg']['rms']
    if inside is None:
        return 'info', 'Against the truth: no epoch to compare.'
    good = inside >= CONSISTENT_INSIDE
    return ('ok' if good else 'warning'), (
        f"Against the truth: RMS {rms:.4f}°, {100 * inside:.2f} % of epochs inside the smoother's "
        f'3σ ellipsoid — {"consistent" if good else "not consistent"} (a consistent smoother: '
        f'99.7 %; below {100 * CONSISTENT_INSIDE:.0f} % it is overconfident or biased).'
    )


def _requirement_line(name: str, c: dict[str, Any], limit_deg: float) -> tuple[str, str]:
    worst = c['angle_deg']['max']
    p95 = c['angle_deg']['p95']
    if worst is None:
        return 'info', f'Against the {name}: no epoch to compare.'
    within = worst <= limit_deg
    return ('ok' if within else 'warning'), (
        f'Against the {name}: max {worst:.4f}°, 95 % of epochs within {p95:.4f}° — '
        f'{"within" if within else "beyond"} the pointing requirement of {limit_deg:g}°.'
    )


def _bias_line(bias: dict[str, Any]) -> tuple[str, str]:
    start = np.asarray(bias['initial_rad_s'], float) * 1e6
    end = np.asarray(bias['final_rad_s'], float) * 1e6
    sig = np.asarray(bias['final_3sigma_rad_s'], float) * 1e6
    axes = ', '.join(f'{e:+.2f} ± {s:.2f}' for e, s in zip(end, sig, strict=True))
    first = ', '.join(f'{v:+.2f}' for v in start)
    steps = len(bias['steps'])
    return 'info', (
        f'Gyro bias: {first} µrad/s at the start, {axes} µrad/s (3σ) at the end'
        + (f'; {steps} step{"s" if steps > 1 else ""} found.' if steps else '.')
    )


def verdict(doc: dict[str, Any], pointing_limit_deg: float) -> list[tuple[str, str]]:
    """The findings of a replay's summary, each (level: ok, info, warning or alarm; sentence)."""
    lines = [_events_line(doc['events'])]
    comparisons = doc['comparisons']
    if 'truth' in comparisons:
        lines.append(_truth_line(comparisons['truth']))
    for key, name in (('prediction', 'prediction'), ('onboard', 'onboard estimate')):
        if key in comparisons:
            lines.append(_requirement_line(name, comparisons[key], pointing_limit_deg))
    lines.append(_bias_line(doc['gyro_bias']))
    lost = doc['pass']['warnings']
    if lost:
        s = 's' if len(lost) > 1 else ''
        what = f'{len(lost)} loss{"es" if s else ""} or doubt{s}'
        lines.append(('warning', f'Reading the pass: {what} (listed below).'))
    return lines


__all__ = ['CONSISTENT_INSIDE', 'verdict']
