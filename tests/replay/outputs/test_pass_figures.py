"""The replay's plotly figures, read as data: titles, units, legends, breaks, events, spans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import plotly.io as pio

from replay.outputs.pass_figures import pass_figures
from replay.outputs.plot_series import COLUMNS
from replay.outputs.replay_outputs import summary


def _figures(planted):
    res = planted[0]
    return res, [json.loads(pio.to_json(f)) for f in pass_figures(res, summary(res))]


def _array(v):
    """A trace's x or y as numpy (plotly may encode arrays as base64 typed arrays)."""
    if isinstance(v, dict) and 'bdata' in v:
        import base64

        return np.frombuffer(base64.b64decode(v['bdata']), np.dtype(v['dtype']))
    return np.array([np.nan if x is None else x for x in v], float)


def test_every_time_plot_has_titles_units_and_a_utc_axis(planted):
    _, figs = _figures(planted)
    ids = [f['layout']['meta']['id'] for f in figs]
    assert ids[:2] == ['attitude', 'availability']
    assert {'error-truth', 'error-prediction', 'error-onboard', 'sigma', 'bias'} <= set(ids)
    for f in figs:
        lay = f['layout']
        assert lay['title']['text'] and lay['xaxis']['type'] == 'date'
        assert lay['xaxis']['title']['text'] == 'time (UTC)'
        if lay['meta']['kind'] == 'series':
            assert lay['yaxis']['title']['text'].endswith(')')  # '(deg)', '(µrad/s)', '(σ)'
            named = [t for t in f['data'] if t.get('showlegend', True) is not False]
            assert len({t['name'] for t in named}) == len(named)  # a legend entry each


def test_events_are_marked_and_outages_shaded_on_every_time_plot(planted):
    res, figs = _figures(planted)
    starts = sorted(e.start_ns * 1e-6 for e in res.events)
    for f in figs:
        if f['layout']['meta']['kind'] != 'series':
            continue
        marks = next(t for t in f['data'] if t.get('name') == 'events')
        assert sorted(marks['x']) == starts
        assert all(t.startswith(('info', 'warning', 'alarm')) for t in marks['text'])
        shapes = f['layout']['shapes']
        spans = [(s['x0'], s['x1']) for s in shapes if s['type'] == 'rect']
        for o in res.expected_outages:
            assert (o['start_ns'] * 1e-6, o['end_ns'] * 1e-6) in spans


def test_outages_are_breaks_and_a_pass_without_gaps_has_none(planted):
    res, figs = _figures(planted)
    by_id = {f['layout']['meta']['id']: f for f in figs}
    for o in res.expected_outages:
        acc = next(
            t for t in by_id[f'innovation-{o["channel"]}']['data'] if t.get('name') == 'accepted'
        )
        x, y = _array(acc['x']), _array(acc['y'])
        inside = (x > o['start_ns'] * 1e-6 + 1e3) & (x < o['end_ns'] * 1e-6 - 1e3)
        assert inside.any() and np.all(np.isnan(y[inside]))
        # every sample of the line is either side of the outage, a NaN between them
        k = np.searchsorted(x, o['start_ns'] * 1e-6)
        assert np.isnan(y[k : k + 2]).any()
    roll = next(t for t in by_id['attitude']['data'] if t.get('name') == 'roll')
    y = _array(roll['y'])
    assert np.isfinite(y).all() and y.size <= 2 * COLUMNS  # the filter grid has no gap; thinned


def test_the_report_stays_under_8_mb(planted):
    assert Path(planted[2]['report']).stat().st_size < 8e6


def test_the_template_is_plotly_s_own():
    from replay.outputs.pass_figures import _template

    assert _template() == pio.templates['plotly_white'].to_plotly_json()
