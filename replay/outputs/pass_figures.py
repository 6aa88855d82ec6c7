"""The replay's plots as plotly figures, shared by ``report.html`` and ``marmotte serve``.

Every time plot has UTC on its x axis (plotly date axis, values in ms since 1970 UTC), a
title, a y-axis title with its unit and a legend; series are drawn as WebGL lines
(``scattergl``) broken at gaps and thinned per pixel column (``replay.outputs.plot_series``).
Events are vertical lines coloured by severity with a marker at the top that names them on
hover; expected outages (eclipse, exclusion cone) are grey spans; with an attitude timeline,
its slews are blue spans. The pages link the plots' time ranges (``replay.outputs.linked_plots``).

Figures, in order: attitude in LVLH (3-2-1 Cardan angles) against the prediction's; the
availability strip (per-sensor readings, expected outages, events); the error against each
comparison, with the smoother's ±3σ band against the truth and the pointing requirement
against the prediction and the onboard estimate; the smoother's 3σ per axis; the gyro bias;
with a plan, the relative position's deviation; with three-setpoint solutions, their
observability (σ3 of the setpoints' rows, candidate counts); per sensor, the normalized innovation with
the χ² gate it is judged by.
"""

from __future__ import annotations

import base64
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import chdtri  # χ² quantiles without importing scipy.stats (0.5 s)

from replay.analysis.attitude_comparison import lvlh_cardan_angles
from replay.analysis.replay_types import ReplayResult
from replay.outputs.plot_series import plot_ready, thin, with_breaks

COLOURS = ('#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b')
SEVERITY_COLOURS = {'info': '#777777', 'warning': '#e69f00', 'alarm': '#c00000'}
_AXES = ('x', 'y', 'z')
_COMPARED = {
    'truth': 'the truth',
    'prediction': 'the prediction',
    'onboard': 'the onboard estimate',
    'three_setpoint': 'the three-setpoint solutions',
}


# A figure as plotly.js takes it, a plain dict ({'data': [trace, …], 'layout': {…}}): built
# through plotly's graph objects, every figure was validated and its template deep-copied,
# 0.4 s of a replay. ``figures_json`` writes them; plotly's own validation reads them in the
# tests (tests/replay/outputs/test_pass_figures.py).
Figure = dict[str, Any]
Trace = dict[str, Any]
_TYPED = {'f4', 'f8', 'i1', 'i2', 'i4', 'u1', 'u2', 'u4'}  # plotly.js's typed-array dtypes


def _typed_array(v: NDArray) -> Any:
    """A numeric array as plotly.js's typed array; anything else as it is.

    Little-endian bytes in base64 under ``bdata``, as plotly's own validators write one.
    """
    a = np.asarray(v)
    code = f'{a.dtype.kind}{a.dtype.itemsize}'
    if a.ndim != 1 or code not in _TYPED:
        return v
    data = np.ascontiguousarray(a, a.dtype.newbyteorder('<')).tobytes()
    return {'dtype': code, 'bdata': base64.b64encode(data).decode('ascii')}


def scatter_trace(**properties: Any) -> Trace:
    """A scatter trace; numeric arrays as typed arrays."""
    return {
        'type': 'scatter',
        **{k: _typed_array(v) if isinstance(v, np.ndarray) else v for k, v in properties.items()},
    }


@cache
def _template() -> dict[str, Any]:
    """The ``plotly_white`` template, in full (plotly.js knows no template by name).

    Read from plotly's own package data, as ``plotly.io.templates`` reads it, without loading
    plotly's figure classes and their validators (and PIL with them) for one dict.
    """
    import json
    from importlib import resources

    try:
        data = resources.files('plotly') / 'package_data' / 'templates' / 'plotly_white.json'
        return json.loads(data.read_text(encoding='utf-8'))
    except OSError:  # stored elsewhere by another plotly: ask plotly
        import plotly.io as pio

        return pio.templates['plotly_white'].to_plotly_json()


def figure_of(traces: list[Trace], layout: dict[str, Any]) -> Figure:
    """A figure of ``traces`` on ``layout`` (``series_layout``), with the pages' template."""
    return {'data': traces, 'layout': {**layout, 'template': _template()}}


def _ms(t_ns: NDArray[np.int64] | int) -> Any:
    """UTC ns to plotly's date values (ms since 1970 UTC)."""
    return np.asarray(t_ns, np.float64) * 1e-6


def _y(v: NDArray[np.float64]) -> NDArray[np.float32]:
    """Plotted values as float32: 7 digits is finer than a plot, and half the page."""
    return np.asarray(v, np.float32)


def _line(x_ms, y, name: str, colour: str, **style: Any) -> Trace:
    x, v = plot_ready(x_ms, y)
    return scatter_trace(
        x=x, y=_y(v), name=name, mode='lines', line={'color': colour, 'width': 1.4, **style}
    )


def series_layout(fid: str, title: str, y_title: str, height: int = 270) -> dict[str, Any]:
    """A time plot's layout: UTC date axis, titles, legend on top, an overlay axis for events.

    Args:
        fid: The plot's id (``layout.meta.id``, the pages' handle on it).
        title: Its title.
        y_title: The y axis's title, with its unit in parentheses.
        height: Pixels.
    """
    return {
        'meta': {'id': fid, 'kind': 'series'},
        'title': {'text': title, 'x': 0.0, 'xanchor': 'left', 'font': {'size': 14}},
        'height': height,
        'margin': {'l': 78, 'r': 24, 't': 58, 'b': 48},
        'xaxis': {
            'type': 'date', 'title': {'text': 'time (UTC)'},
            'hoverformat': '%Y-%m-%d %H:%M:%S.%L UTC', 'nticks': 10,
        },
        'yaxis': {'title': {'text': y_title}, 'nticks': 8, 'zeroline': True},
        'yaxis2': {'overlaying': 'y', 'range': [0, 1], 'visible': False, 'fixedrange': True},
        'legend': {'traceorder': 'normal', 'orientation': 'h', 'x': 1.0, 'xanchor': 'right', 'y': 1.02, 'yanchor': 'bottom'},
        'hovermode': 'x',
        'showlegend': True,
    }  # fmt: skip


def _spans(doc: dict[str, Any], legs: list[dict[str, Any]], end_ns: int) -> list[dict]:
    """Shapes: expected outages (grey), slews (blue) and events (severity-coloured lines)."""
    shapes = [
        {
            'type': 'rect', 'xref': 'x', 'yref': 'paper', 'y0': 0, 'y1': 1, 'layer': 'below',
            'x0': o['start_ns'] * 1e-6, 'x1': o['end_ns'] * 1e-6, 'line': {'width': 0},
            'fillcolor': 'rgba(150,150,150,0.18)',
        }
        for o in doc['expected_outages']
    ]  # fmt: skip
    shapes += [
        {
            'type': 'rect', 'xref': 'x', 'yref': 'paper', 'y0': 0, 'y1': 1, 'layer': 'below',
            'x0': s['start_ns'] * 1e-6, 'x1': (s['end_ns'] or end_ns) * 1e-6,
            'line': {'width': 0}, 'fillcolor': 'rgba(31,119,180,0.10)',
        }
        for s in legs
        if s['kind'] == 'slew'
    ]  # fmt: skip
    shapes += [
        {
            'type': 'line', 'xref': 'x', 'yref': 'paper', 'y0': 0, 'y1': 1,
            'x0': e['start_ns'] * 1e-6, 'x1': e['start_ns'] * 1e-6,
            'line': {'color': SEVERITY_COLOURS[e['severity']], 'width': 1, 'dash': 'dot'},
        }
        for e in doc['events']
    ]  # fmt: skip
    return shapes


def _event_markers(doc: dict[str, Any], yaxis: str = 'y2', y: Any = 0.97) -> Trace:
    """One marker per event at the top of the plot, naming it on hover."""
    ev = doc['events']
    return scatter_trace(
        x=[e['start_ns'] * 1e-6 for e in ev],
        y=[y] * len(ev) if not isinstance(y, list) else y,
        yaxis=yaxis, mode='markers', name='events',
        marker={
            'symbol': 'triangle-down', 'size': 9,
            'color': [SEVERITY_COLOURS[e['severity']] for e in ev],
        },
        text=[f'{e["severity"]} {e["kind"]}: {e["message"]}' for e in ev],
        hovertemplate='%{text}<extra></extra>',
    )  # fmt: skip


def _figure(layout: dict[str, Any], traces: list, doc: dict[str, Any], res: ReplayResult) -> Figure:
    if doc['events']:
        traces = [*traces, _event_markers(doc)]
    return figure_of(traces, {**layout, 'shapes': _spans(doc, res.legs, int(res.fi.t_ns[-1]))})


def attitude_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure:
    """3-2-1 Cardan angles in LVLH, reconstructed (solid) and predicted (dashed), deg."""
    x = _ms(res.fi.t_ns)
    angles = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.smoothed.q))
    names = ('roll', 'pitch', 'yaw')
    traces = [_line(x, angles[:, i], n, COLOURS[i]) for i, n in enumerate(names)]
    title = 'attitude in LVLH: 3-2-1 Cardan angles'
    if res.predicted_q is not None:
        pred = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.predicted_q))
        traces += [
            _line(x, pred[:, i], f'{n} predicted', COLOURS[i], dash='dash')
            for i, n in enumerate(names)
        ]
        title += f', reconstructed and predicted ({res.prediction_name}, dashed)'
    return _figure(series_layout('attitude', title, 'angle (deg)'), traces, doc, res)


def availability_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure:
    """Per sensor, when readings arrive; expected outages in grey; events on the last row.

    A stream is available between consecutive readings closer than three nominal periods.
    """
    names = list(doc['sensors'])
    traces: list = []
    for row, name in enumerate(names):
        t, _ = res.inputs.values(name)
        xs, ys = thin(*with_breaks(_ms(t), np.full(t.size, float(row)), 3.0))
        traces.append(
            scatter_trace(
                x=xs, y=ys, mode='lines', name=name, showlegend=False,
                line={'color': COLOURS[row % len(COLOURS)], 'width': 12},
                hovertemplate=f'{name}: reading<extra></extra>',
            )
        )  # fmt: skip
    shapes, mid_ms, rows_of, hover = [], [], [], []
    for o in doc['expected_outages']:
        if o['channel'] not in names:
            continue
        row = names.index(o['channel'])
        shapes.append({
            'type': 'rect', 'xref': 'x', 'yref': 'y', 'layer': 'above',
            'y0': row - 0.42, 'y1': row + 0.42, 'x0': o['start_ns'] * 1e-6,
            'x1': o['end_ns'] * 1e-6, 'line': {'width': 0}, 'fillcolor': 'rgba(120,120,120,0.55)',
        })  # fmt: skip
        mid_ms.append(0.5 * (o['start_ns'] + o['end_ns']) * 1e-6)
        rows_of.append(row)
        hover.append(f'{o["channel"]}: expected outage, {o["reason"]} ({o["duration_s"]:.0f} s)')
    outage_hover = scatter_trace(
        x=mid_ms, y=rows_of, text=hover, mode='markers',
        marker={'size': 1, 'color': 'rgba(0,0,0,0)'}, name='expected outages',
        hovertemplate='%{text}<extra></extra>', showlegend=False,
    )  # fmt: skip
    rows = [*names, 'events']
    if doc['events']:
        traces.append(_event_markers(doc, 'y', [len(names)] * len(doc['events'])))
    layout = series_layout(
        'availability', 'readings per sensor, expected outages (grey) and events', ''
    )
    layout['meta']['kind'] = 'strip'
    layout.update(height=92 + 30 * len(rows), showlegend=False, hovermode='closest')
    layout['yaxis'] = {
        'tickvals': list(range(len(rows))), 'ticktext': rows, 'range': [len(rows) - 0.5, -0.5],
        'fixedrange': True, 'zeroline': False, 'title': {'text': 'stream'},
    }  # fmt: skip
    layout['shapes'] = shapes + [
        s for s in _spans(doc, res.legs, int(res.fi.t_ns[-1])) if s['type'] == 'line'
    ]
    return figure_of([*traces, outage_hover], layout)


def error_figures(res: ReplayResult, doc: dict[str, Any]) -> list[Figure]:
    """Per comparison, the error per body axis (deg) and what it is judged against.

    Against the truth, the smoother's ±3σ (its largest axis) as a band: a consistent smoother
    stays inside; against the three-setpoint solutions, the band of both covariances and where
    the two disagree beyond it. Against another estimate (prediction, onboard), the pointing requirement
    ``[events] pointing_error_deg`` on the total angle: the smoother's covariance says nothing
    of how far a prediction may be.
    """
    limit = float(res.inputs.events['pointing_error_deg'])
    figs = []
    for key, c in res.comparisons.items():
        x = _ms(c.t_ns)
        err = np.degrees(c.error)
        traces: list = []
        if key in ('truth', 'three_setpoint'):
            traces += _sigma_band(x, c, key)
        else:
            traces.append(_line(x, np.degrees(c.angle), 'total angle', '#222222'))
            span = [x[0], x[-1]] if x.size else []
            traces.append(
                scatter_trace(
                    x=span, y=[limit] * len(span), mode='lines', name=f'requirement {limit:g}°',
                    line={'color': SEVERITY_COLOURS['alarm'], 'dash': 'dash', 'width': 1.2},
                )
            )  # fmt: skip
        traces += [_line(x, err[:, i], f'{a} axis', COLOURS[i]) for i, a in enumerate(_AXES)]
        what = _COMPARED.get(key, key)
        title = f'attitude error against {what} (body axes)'
        figs.append(_figure(series_layout(f'error-{key}', title, 'error (deg)'), traces, doc, res))
    return figs


def _sigma_band(x: Any, c: Any, key: str) -> list:
    """±3σ of the comparison (its largest axis) as a band, and where an axis is beyond it.

    Against the three-setpoint solutions (two independent estimates, their covariances
    summed) red markers show the epochs beyond: where the solutions and the filter disagree.
    """
    whose = 'smoother' if key == 'truth' else 'smoother + solutions'
    xb, up = plot_ready(x, np.degrees(3 * c.sigma.max(axis=1)))
    traces = [
        scatter_trace(x=xb, y=_y(up), mode='lines', line={'width': 0}, showlegend=False, hoverinfo='skip'),
        scatter_trace(
            x=xb, y=_y(-up), mode='lines', line={'width': 0}, fill='tonexty',
            fillcolor='rgba(120,120,120,0.25)', name=f'±3σ ({whose}, largest axis)',
        ),
    ]  # fmt: skip
    if key == 'three_setpoint':
        beyond = np.any(np.abs(c.error) > 3 * c.sigma, axis=1)
        traces.append(
            scatter_trace(
                x=x[beyond], y=_y(np.degrees(c.angle[beyond])), mode='markers',
                name='beyond the combined 3σ', marker={'color': SEVERITY_COLOURS['alarm'], 'size': 5},
            )
        )  # fmt: skip
    return traces


def sigma_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure:
    """The smoother's 3σ per body axis, deg (dashes keep equal axes from hiding each other)."""
    x = _ms(res.fi.t_ns)
    s3 = np.degrees(3 * res.smoothed.attitude_sigma)
    traces = [
        _line(x, s3[:, i], f'{a} axis', COLOURS[i], dash=d, width=w)
        for i, (a, d, w) in enumerate(zip(_AXES, ('solid', 'dash', 'dot'), (3.0, 2.0, 1.4), strict=True))
    ]  # fmt: skip
    return _figure(
        series_layout('sigma', "smoother's 3σ per body axis", '3σ (deg)'), traces, doc, res
    )


def bias_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure:
    """The smoothed gyro bias per body axis, µrad/s."""
    x = _ms(res.fi.t_ns)
    b = res.smoothed.bias * 1e6
    traces = [_line(x, b[:, i], f'{a} axis', COLOURS[i]) for i, a in enumerate(_AXES)]
    return _figure(series_layout('bias', 'gyro bias (smoothed)', 'bias (µrad/s)'), traces, doc, res)


def plan_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure | None:
    """The relative position flown less planned, target LVLH, m (with a plan)."""
    if res.plan is None:
        return None
    x = _ms(res.plan.t_utc_ns)
    dev = res.plan.deviation_lvlh
    traces = [_line(x, dev[:, i], a, COLOURS[i]) for i, a in enumerate(_AXES)]
    title = 'relative position: flown − planned, target LVLH'
    return _figure(series_layout('plan', title, 'deviation (m)'), traces, doc, res)


def observability_figure(res: ReplayResult, doc: dict[str, Any]) -> Figure | None:
    """With ``[reconstruct]``: σ3 of the setpoints' rows (0 at a tangency) and the candidates."""
    if res.setpoints is None or res.setpoints.series.singular is None:
        return None
    series = res.setpoints.series
    x = _ms(series.t_ns)
    traces = [
        _line(x, series.singular[:, 2], 'σ3 (rad per rad)', COLOURS[0]),
        _line(x, series.candidates.astype(float), 'candidates', COLOURS[1], dash='dot'),
    ]
    title = 'three-setpoint observability: smallest singular value and candidate count'
    return _figure(series_layout('observability', title, 'σ3 / count'), traces, doc, res)


def _innovation_dof(res: ReplayResult) -> dict[str, int]:
    """Each sensor's measurement size, the χ² gate's degrees of freedom."""
    from reconstruct.filter_measurements import DihedralPairMeasurements

    return {
        m.name: 2 if isinstance(m, DihedralPairMeasurements) else 3 for m in res.fi.measurements
    }


def innovation_figures(res: ReplayResult, doc: dict[str, Any]) -> list[Figure]:
    """Per sensor, √NIS (the innovation in units of its predicted σ) and the χ² gate on it."""
    x = _ms(res.fi.t_ns)
    p_gate = res.inputs.settings.gate_probability
    dof = _innovation_dof(res)
    figs = []
    for k, (name, nis) in enumerate(res.record.nis.items()):
        decision = res.record.decision[name]
        root = np.sqrt(np.where(decision >= 0, nis, np.nan))
        traces: list = []
        for code, label, colour, symbol in (
            (0, 'accepted', COLOURS[k % len(COLOURS)], 'circle'),
            (1, 'rejected by the gate', SEVERITY_COLOURS['alarm'], 'x'),
            (2, 'rejected as disturbed', SEVERITY_COLOURS['warning'], 'diamond'),
        ):
            xs, ys = plot_ready(x, np.where(decision == code, root, np.nan))
            if np.isfinite(ys).any():
                # accepted readings as a line (broken at gaps): thousands of SVG markers
                # would cost seconds to draw; the rejected ones, fewer, as markers
                style: dict[str, Any] = (
                    {'mode': 'lines', 'line': {'color': colour, 'width': 1.2}}
                    if code == 0
                    else {
                        'mode': 'markers',
                        'marker': {'color': colour, 'size': 6, 'symbol': symbol},
                    }
                )
                traces.append(scatter_trace(x=xs, y=_y(ys), name=label, **style))
        gate = float(np.sqrt(chdtri(dof.get(name, 3), 1.0 - p_gate)))  # χ²(dof) quantile p_gate
        traces.append(
            scatter_trace(
                x=[x[0], x[-1]], y=[gate, gate], mode='lines',
                name=f'gate √χ²({dof.get(name, 3)}, {p_gate:g}) = {gate:.2f}',
                line={'color': SEVERITY_COLOURS['alarm'], 'dash': 'dash', 'width': 1.2},
            )
        )  # fmt: skip
        title = f'{name}: normalized innovation and its χ² gate'
        layout = series_layout(f'innovation-{name}', title, '√NIS (σ)')
        figs.append(_figure(layout, traces, doc, res))
    return figs


def pass_figures(res: ReplayResult, doc: dict[str, Any]) -> list[Figure]:
    """Every figure of the pass, in page order (see the module)."""
    figs = [attitude_figure(res, doc), availability_figure(res, doc)]
    figs += error_figures(res, doc)
    figs += [sigma_figure(res, doc), bias_figure(res, doc)]
    figs += [f for f in (plan_figure(res, doc), observability_figure(res, doc)) if f is not None]
    figs += innovation_figures(res, doc)
    return figs


def figures_json(figs: list[Figure]) -> str:
    """The figures as one JSON array, safe inside an HTML ``<script>`` element."""
    import plotly.io as pio

    text = '[' + ','.join(pio.to_json(f, validate=False) for f in figs) + ']'
    return text.replace('<', '\\u003c')


__all__ = [
    'COLOURS', 'SEVERITY_COLOURS', 'figure_of', 'figures_json', 'pass_figures', 'scatter_trace',
    'series_layout',
]  # fmt: skip
