"""``foxglove-layout.json``: a Foxglove (and Lichtblick) layout for the replay's ``replay.mcap``.

Import it in Foxglove (Layouts → Import from file) beside ``replay.mcap`` to get, without
building a panel by hand: a 3D panel on the spacecraft-centred frames (``body``,
``body_predicted``, ``body_onboard`` in ``gcrf``); plots of each attitude error's angle and
per-axis error with the smoother's 3σ (deg), of the gyro bias (rad/s) and of each sensor's
normalized innovation squared; with ``/three_setpoint``, its σ3 and candidate count; a log panel on ``/events`` (and one on ``/timeline`` with an
attitude timeline). Only channels the replay wrote are
named: a pass without a truth gets no truth plot.

The file follows the layout JSON Foxglove exports: ``configById`` (panel id → its settings),
``layout`` (the split tree of panel ids), ``globalVariables``, ``userNodes``,
``playbackConfig``. Message paths are Foxglove's (``/gyro_bias.x``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ingest.atomic import atomic_output

_COLOURS = ('#e6194b', '#3cb44b', '#4363d8', '#f58231', '#911eb4', '#46f0f0')


def _series(path: str, label: str, k: int) -> dict[str, Any]:
    colour = _COLOURS[k % len(_COLOURS)]
    return {
        'value': path,
        'label': label,
        'enabled': True,
        'timestampMethod': 'receiveTime',
        'color': colour,
    }


def _plot(title: str, paths: list[tuple[str, str]]) -> dict[str, Any]:
    """A Plot panel of ``(message path, label)`` series against the log time."""
    return {
        'title': title,
        'paths': [_series(path, label, k) for k, (path, label) in enumerate(paths)],
        'showLegend': True,
        'legendDisplay': 'floating',
        'xAxisVal': 'timestamp',
        'isSynced': True,
    }


def _split(ids: list[str], direction: str) -> Any:
    """A balanced split tree of panel ids."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {
        'direction': direction,
        'first': _split(ids[:half], direction),
        'second': _split(ids[half:], direction),
        'splitPercentage': 100 * half / len(ids),
    }


def foxglove_layout(topics: list[str]) -> dict[str, Any]:
    """The layout for a ``replay.mcap`` holding ``topics`` (see the module)."""
    config: dict[str, Any] = {}
    poses = [t for t in topics if t.startswith('/attitude/') and '/error/' not in t]
    config['3D!marmotte'] = {
        'followTf': 'gcrf',
        'followMode': 'follow-pose',
        'topics': {t: {'visible': True} for t in poses},
        'transforms': {'showLabel': True, 'axisScale': 1.0},
    }
    plots = []
    for t in sorted(x for x in topics if x.startswith('/attitude/error/')):
        ref = t.rsplit('/', 1)[-1]
        series = [(f'{t}.angle_deg', f'{ref} angle, deg')]
        series += [(f'{t}.{a}_deg', f'{ref} {a}, deg') for a in 'xyz']
        series += [(f'{t}.sigma3_{a}_deg', f'3σ {a}, deg') for a in 'xyz']
        plots.append((f'Plot!error_{ref}', _plot(f'attitude error against {ref} (deg)', series)))
    if '/gyro_bias' in topics:
        series = [(f'/gyro_bias.{a}', f'bias {a}, rad/s') for a in 'xyz']
        plots.append(('Plot!gyro_bias', _plot('gyro bias (rad/s)', series)))
    if '/three_setpoint' in topics:  # how well the three setpoints fix the attitude
        series = [('/three_setpoint.sigma_3', 'σ3'), ('/three_setpoint.candidates', 'candidates')]
        plots.append(('Plot!three_setpoint', _plot('three-setpoint observability', series)))
    residuals = sorted(t for t in topics if t.startswith('/residuals/'))
    if residuals:
        series = [(f'{t}.nis', f'{t.rsplit("/", 1)[-1]} NIS') for t in residuals]
        plots.append(('Plot!residuals', _plot('normalized innovation squared', series)))
    config.update(dict(plots))
    right = [pid for pid, _ in plots]
    if '/events' in topics:
        config['RosOut!events'] = {'topicToRender': '/events', 'minLogLevel': 1, 'searchTerms': []}
        right.append('RosOut!events')
    if '/timeline' in topics:  # the timeline's legs and slews as flown
        config['RosOut!timeline'] = {
            'topicToRender': '/timeline',
            'minLogLevel': 1,
            'searchTerms': [],
        }
        right.append('RosOut!timeline')
    layout = (
        {
            'direction': 'row',
            'first': '3D!marmotte',
            'second': _split(right, 'column'),
            'splitPercentage': 40,
        }
        if right
        else '3D!marmotte'
    )
    return {
        'configById': config,
        'globalVariables': {},
        'userNodes': {},
        'playbackConfig': {'speed': 1.0},
        'layout': layout,
    }


def named_topics(layout: dict[str, Any]) -> set[str]:
    """Every channel a layout reads (its message paths' topics, 3D topics, log topics)."""
    out: set[str] = set()
    for panel in layout['configById'].values():
        for p in panel.get('paths', []):
            out.add(p['value'].split('.', 1)[0])
        out.update(panel.get('topics', {}))
        if 'topicToRender' in panel:
            out.add(panel['topicToRender'])
    return out


def write_foxglove_layout(topics: list[str], path: Path) -> Path:
    """Write the layout for ``topics`` atomically."""
    with atomic_output(path, 'w') as f:
        json.dump(foxglove_layout(topics), f, indent=2)
        f.write('\n')
    return path


__all__ = ['foxglove_layout', 'named_topics', 'write_foxglove_layout']
