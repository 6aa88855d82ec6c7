"""What ``marmotte replay`` writes into its output directory, each file atomically.

- ``summary.json``: pass span, per-sensor statistics, error statistics against each
  comparison (prediction, truth, onboard estimate), gyro bias, events and expected outages;
  its JSON Schema is ``docs/summary.schema.json``.
- ``replay.mcap``: frames, poses, residuals, errors, bias and events for Foxglove, Lichtblick
  and Rerun (``replay.outputs.replay_mcap``).
- ``attitude.aem``: CCSDS AEM v2 (KVN) of the smoothed attitude with its rates, GCRF to body.
- ``console.json``: the time series thinned for ``marmotte serve``'s console
  (``replay.outputs.console_series``).
- ``report.html``: one self-contained page (inline SVG, no network): the attitude as 3-2-1
  Cardan angles in LVLH against the prediction's, per-sensor availability with expected outages
  and the events timeline, attitude error against prediction and truth with the smoother's 3σ
  envelope, gyro bias, per-sensor innovations, and with a plan its impulses planned and executed
  and the relative position's deviation from it; drag on a plot to zoom in time, double-click to
  reset.
"""

from __future__ import annotations

import html
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ingest.atomic import atomic_output
from replay.analysis.attitude_comparison import lvlh_cardan_angles
from replay.analysis.replay_types import ReplayResult
from replay.ccsds.aem import aem_from_attitude, write_aem
from replay.outputs.console_series import write_console_series
from replay.outputs.foxglove_layout import write_foxglove_layout
from replay.outputs.output_set import begin_output_set, finish_output_set, new_run_id
from replay.outputs.pass_verdict import verdict
from replay.outputs.replay_mcap import write_replay_mcap
from replay.outputs.svg_plot import COLOURS, CSS, PAD, WIDTH, ZOOM_JS, line_plot
from replay.prediction.attitude_timeline import AttitudeTimeline, timeline_aem

SCHEMA_VERSION = '1.1'  # 1.1: an ISO-8601 UTC X_utc beside every X_ns


def _stats(x: NDArray[np.float64]) -> dict[str, float]:
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return {'count': 0, 'rms': float('nan'), 'max': float('nan'), 'p95': float('nan')}
    return {
        'count': int(x.size),
        'rms': float(np.sqrt(np.mean(x**2))),
        'max': float(np.max(x)),
        'p95': float(np.percentile(x, 95)),
    }


def summary(res: ReplayResult) -> dict[str, Any]:
    """The ``summary.json`` document (angles in degrees, rates in rad/s, times UTC ns)."""
    from reconstruct.attitude_filter import (
        REASON_ACCEPTED,
        REASON_DISTURBED,
        REASON_GATED,
        REASON_REINIT,
    )

    rec, sm, t = res.record, res.smoothed, res.fi.t_ns
    sensors = {}
    for spec in [None, *res.inputs.sensors]:
        name = res.inputs.gyro if spec is None else spec.name
        stream = res.inputs.recorded[name]
        ts, _ = res.inputs.values(name)
        entry: dict[str, Any] = {
            'topic': stream.source.topic,
            'kind': 'gyro' if spec is None else spec.kind,
            'count': int(ts.size),
            'rate_hz': float(stream.quality.rate_hz),
            'first_ns': int(ts[0]) if ts.size else 0,
            'last_ns': int(ts[-1]) if ts.size else 0,
        }
        if spec is not None:
            dec, innov, nis = (rec.decision[name], rec.innovations[name], rec.nis[name])
            ok = dec == REASON_ACCEPTED
            entry.update(
                {
                    'accepted': int(np.count_nonzero(ok)),
                    'rejected_gate': int(np.count_nonzero(dec == REASON_GATED)),
                    'rejected_disturbed': int(np.count_nonzero(dec == REASON_DISTURBED)),
                    'used_to_reinitialize': int(np.count_nonzero(dec == REASON_REINIT)),
                    'residual_rms_deg': float(
                        np.degrees(np.sqrt(np.mean(np.sum(innov[ok] ** 2, axis=1))))
                    )
                    if ok.any()
                    else float('nan'),
                    'mean_nis': float(np.mean(nis[ok])) if ok.any() else float('nan'),
                }
            )
        sensors[name] = entry
    comparisons = {}
    for key, c in res.comparisons.items():
        comparisons[key] = {
            'count': int(c.t_ns.size),
            'angle_deg': _stats(np.degrees(c.angle)),
            'per_axis_rms_deg': np.degrees(np.sqrt(np.mean(c.error**2, axis=0))).tolist(),
            'inside_3sigma': c.inside_3sigma,
            'inside_3sigma_axes': c.inside_3sigma_axes,
            'mean_nees': float(np.mean(c.nees)) if c.t_ns.size else float('nan'),
        }
    if res.prediction_name:
        comparisons['prediction']['law'] = res.prediction_name
    doc = {
        'schema_version': SCHEMA_VERSION,
        'pass': {
            'file': str(Path(res.inputs.recorded.path).resolve()),
            'format': res.inputs.recorded.format,
            'mission': res.inputs.mission.name,
            'start_ns': int(t[0]),
            'end_ns': int(t[-1]),
            'duration_s': float((t[-1] - t[0]) * 1e-9),
            'filter_steps': int(t.size),
            'warnings': [str(w) for w in res.inputs.recorded.warnings],
        },
        'sensors': sensors,
        'comparisons': comparisons,
        'gyro_bias': {
            'initial_rad_s': sm.bias[0].tolist(),
            'final_rad_s': sm.bias[-1].tolist(),
            'final_3sigma_rad_s': (3 * sm.bias_sigma[-1]).tolist(),
            'steps': [
                {'t_ns': st.t_ns, 'step_rad_s': st.step_rad_s.tolist()} for st in res.bias_steps
            ],
        },
        'attitude_3sigma_deg': _stats(np.degrees(3 * np.max(sm.attitude_sigma, axis=1))),
        'events': [e.as_dict() for e in res.events],
        'expected_outages': res.expected_outages,
        'conventions': {k: c.as_dict() for k, c in res.inputs.conventions.items()},
        'mountings': {k: m.as_dict() for k, m in res.inputs.mountings.items()},
        'misalignments': {
            k: {**m.as_dict(), 'applied': res.misalignment_applied}
            for k, m in res.misalignments.items()
        },
    }
    if sm.calibration is not None and sm.calibration.size:
        doc['gyro_calibration'] = _calibration_summary(res)
    if res.plan is not None:
        doc['plan'] = _plan_summary(res)
    if res.legs:
        doc['timeline'] = res.legs
    if res.setpoints is not None:
        from reconstruct.status import SolutionStatus

        series = res.setpoints.series
        counts = np.bincount(series.status, minlength=len(SolutionStatus))
        doc['setpoint_solutions'] = {
            'control': list(series.sensors),
            'epochs': int(series.t_ns.size),
            'status_counts': {st.name.lower(): int(counts[st]) for st in SolutionStatus},
            'bias_removed': list(res.setpoints.bias_removed),
        }
    return with_utc(json.loads(json.dumps(doc, default=float).replace('NaN', 'null')))


def utc_iso(t_ns: int) -> str:
    """ISO-8601 UTC to the ns (``2026-06-21T06:00:00.000000000Z``) of a UTC ns time."""
    from datetime import UTC, datetime

    sec, ns = divmod(int(t_ns), 10**9)
    return datetime.fromtimestamp(sec, UTC).strftime('%Y-%m-%dT%H:%M:%S') + f'.{ns:09d}Z'


def with_utc(obj: Any) -> Any:
    """``obj`` with an ISO-8601 UTC ``X_utc`` beside every integer ``X_ns`` (a reader's time)."""
    if isinstance(obj, list):
        return [with_utc(v) for v in obj]
    if not isinstance(obj, dict):
        return obj
    out: dict[str, Any] = {}
    for k, v in obj.items():
        out[k] = with_utc(v)
        if k.endswith('_ns') and isinstance(v, int) and not isinstance(v, bool):
            out[k[:-3] + '_utc'] = utc_iso(v)
    return out


def _calibration_summary(res: ReplayResult) -> dict[str, Any]:
    """The smoothed gyro scale factors and misalignments, with their final 3σ."""
    from reconstruct.gyro_calibration import MISALIGNMENT_PAIRS

    sm, s = res.smoothed, res.inputs.settings
    values, sigma3 = sm.calibration[-1], 3 * sm.calibration_sigma[-1]
    out: dict[str, Any] = {}
    off = 0
    if s.scale_factor:
        out['scale_factor'] = values[:3].tolist()
        out['scale_factor_3sigma'] = sigma3[:3].tolist()
        off = 3
    if s.misalignment:
        names = ['xyz'[i] + 'xyz'[j] for i, j in MISALIGNMENT_PAIRS]
        out['misalignment_rad'] = dict(zip(names, values[off:].tolist(), strict=True))
        out['misalignment_3sigma_rad'] = dict(zip(names, sigma3[off:].tolist(), strict=True))
    return out


def _plan_summary(res: ReplayResult) -> dict[str, Any]:
    """The plan comparison: each impulse planned and executed, deviations, predicted miss."""
    cmp, plan = res.plan, res.inputs.plan.plan
    impulses = []
    for k, ex in enumerate(cmp.executed, start=1):
        entry: dict[str, Any] = {
            'index': k,
            'planned_t_ns': plan.epoch_utc_ns + round(ex.planned_t_s * 1e9),
            'planned_dv_lvlh_m_s': ex.planned_dv_lvlh.tolist(),
            'observed': ex.observed,
        }
        if ex.observed:
            entry.update(
                {
                    'executed_t_ns': plan.epoch_utc_ns + round(ex.estimated_t_s * 1e9),
                    'executed_dv_lvlh_m_s': ex.estimated_dv_lvlh.tolist(),
                    'sigma_dv_lvlh_m_s': ex.sigma_dv_lvlh.tolist(),
                    'magnitude_ratio': ex.magnitude_ratio,
                    'direction_error_deg': float(np.degrees(ex.direction_error_rad)),
                    'epoch_error_s': ex.epoch_error_s,
                    'residual_rms': ex.residual_rms,
                }
            )
        impulses.append(entry)
    dev = cmp.deviation_lvlh
    return {
        'file': str(res.inputs.mission.path.parent / res.inputs.mission.raw['plan']['file']),
        'navigation': res.inputs.plan.navigation,
        'navigation_count': int(cmp.t_utc_ns.size),
        'impulses': impulses,
        'deviation_rms_lvlh': np.sqrt(np.nanmean(dev**2, axis=0)).tolist(),
        'deviation_max_lvlh': np.nanmax(np.abs(dev), axis=0).tolist(),
        'outside_box_fraction': float(np.mean(cmp.outside_box)),
        'predicted_final_lvlh': cmp.predicted_final_lvlh.tolist(),
        'predicted_miss_lvlh': cmp.predicted_miss_lvlh.tolist(),
    }


def write_summary(doc: dict[str, Any], path: Path) -> Path:
    """``summary.json`` (the document of ``summary``), atomically."""
    with atomic_output(path, 'w') as handle:
        json.dump(doc, handle, indent=2)
        handle.write('\n')
    return path


def body_rates(res: ReplayResult, k: NDArray[np.int64]) -> NDArray[np.float64]:
    """The gyro's rates at filter steps ``k``, corrected: body axes, rad/s.

    With the smoothed bias and, when the filter estimated them, scale factors and
    misalignments (``reconstruct.gyro_calibration``).
    """
    from reconstruct.gyro_calibration import GyroParameters

    sm = res.smoothed
    if sm.calibration is None or not sm.calibration.size:
        return res.fi.gyro[k] - sm.bias[k]
    c = np.hstack([sm.bias[k], sm.calibration[k]])
    return GyroParameters.from_size(c.shape[1]).correct_many(c, res.fi.gyro[k])


def write_attitude_aem(res: ReplayResult, path: Path, *, every: int = 10) -> Path:
    """The smoothed attitude (every ``every``-th filter step) and its rates as an AEM v2.

    ``OBJECT_NAME`` and ``OBJECT_ID`` come from ``[mission] object_name`` and ``object_id``
    (the mission's name and ``UNKNOWN`` when absent); ``CREATION_DATE`` is the time of writing.
    """
    table = res.inputs.mission.raw.get('mission') or {}
    k = np.unique(np.r_[np.arange(0, res.fi.t_ns.size, every), res.fi.t_ns.size - 1])
    omega = body_rates(res, k)
    aem = aem_from_attitude(
        res.fi.t_ns[k], Rotation.from_quat(res.smoothed.q[k]),
        reference_frame='GCRF',
        object_name=table.get('object_name', res.inputs.mission.name.upper()),
        object_id=table.get('object_id', 'UNKNOWN'),
        omega_spacecraft=omega,
        comments=['smoothed attitude (MEKF + RTS) reconstructed by marmotte replay'],
    )  # fmt: skip
    return write_aem(aem, path, inputs=[res.inputs.recorded.path, res.inputs.mission.path])


def write_predicted_aem(res: ReplayResult, path: Path, *, every: int = 10) -> Path:
    """The timeline prediction over the pass as an AEM v2, one segment per leg and slew."""
    table = res.inputs.mission.raw.get('mission') or {}
    t = res.fi.t_ns[np.unique(np.r_[np.arange(0, res.fi.t_ns.size, every), res.fi.t_ns.size - 1])]
    aem = timeline_aem(
        res.predictor, t, reference_frame='GCRF',
        object_name=table.get('object_name', res.inputs.mission.name.upper()),
        object_id=table.get('object_id', 'UNKNOWN'),
    )  # fmt: skip
    return write_aem(aem, path, inputs=[res.inputs.mission.path])


# ---- report.html ---------------------------------------------------------------------------

_SEVERITYCOLOURS = {'info': '#777777', 'warning': '#e69f00', 'alarm': '#c00000'}


def _timeline(res: ReplayResult, doc: dict[str, Any], t0_ns: int) -> str:
    """Per-sensor availability (bars where readings arrive), expected outages, and events.

    A stream is available between consecutive readings closer than three nominal periods;
    expected outages are hatched grey; events are coloured by severity on the last row.
    """
    names = list(doc['sensors'])
    row_h, top = 18, 24
    height = top + row_h * (len(names) + 1) + 24
    span = max((int(res.fi.t_ns[-1]) - t0_ns) * 1e-9, 1.0)

    def px(t_ns) -> float:
        return PAD + (t_ns - t0_ns) * 1e-9 / span * (WIDTH - 2 * PAD)

    parts = [
        f'<svg class="plot timeline" viewBox="0 0 {WIDTH} {height}" data-t0="0.0" data-t1="{span}" '
        f'data-pad="{PAD}" data-h="{height}">',
        f'<text x="{PAD}" y="14" class="title">sensor availability, expected outages (grey) and events</text>',
    ]
    for row, name in enumerate(names):
        y = top + row * row_h
        parts.append(f'<text x="2" y="{y + 12}" class="tick">{html.escape(name)}</text>')
        t, _ = res.inputs.values(name)
        if t.size:
            period = float(np.median(np.diff(t))) if t.size > 1 else 1e9
            cut = np.flatnonzero(np.diff(t) > 3 * period)
            starts = np.r_[t[0], t[cut + 1]]
            ends = np.r_[t[cut], t[-1]]
            for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
                parts.append(
                    f'<rect x="{px(a):.2f}" y="{y + 2}" width="{max(px(b) - px(a), 0.5):.2f}" '
                    f'height="{row_h - 6}" fill="{COLOURS[row % len(COLOURS)]}" opacity="0.7"/>'
                )
        for o in doc['expected_outages']:
            if o['channel'] == name:
                parts.append(
                    f'<rect x="{px(o["start_ns"]):.2f}" y="{y + 2}" width="{px(o["end_ns"]) - px(o["start_ns"]):.2f}" '
                    f'height="{row_h - 6}" fill="#bbbbbb" opacity="0.6"><title>{html.escape(o["reason"])}</title></rect>'
                )
    y = top + len(names) * row_h
    parts.append(f'<text x="2" y="{y + 12}" class="tick">events</text>')
    for e in doc['events']:
        x0, x1 = px(e['start_ns']), px(e['end_ns'])
        parts.append(
            f'<rect class="event" x="{x0 - 1:.2f}" y="{y + 1}" width="{max(x1 - x0, 0) + 2:.2f}" height="{row_h - 4}" '
            f'fill="{_SEVERITYCOLOURS[e["severity"]]}"><title>{html.escape(e["kind"] + ": " + e["message"])}</title></rect>'
        )
    for k in range(6):
        tv = k * span / 5
        parts.append(
            f'<text x="{px(t0_ns + tv * 1e9):.1f}" y="{height - 6}" class="tick" text-anchor="middle">{tv:.0f} s</text>'
        )
    parts.append('</svg>')
    return '\n'.join(parts)


def report_html(res: ReplayResult, doc: dict[str, Any]) -> str:
    """The self-contained report page (``doc``: the pass's ``summary``)."""
    t0 = int(res.fi.t_ns[0])
    t_s = (res.fi.t_ns - t0) * 1e-9
    sig3 = np.degrees(3 * res.smoothed.attitude_sigma)
    angles = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.smoothed.q))
    series = [(a, angles[:, i], COLOURS[i]) for i, a in enumerate(('roll', 'pitch', 'yaw'))]
    if res.predicted_q is not None:
        predicted = np.degrees(lvlh_cardan_angles(res.inputs.orbit, res.fi.t_ns, res.predicted_q))
        series += [
            (f'{a} predicted', predicted[:, i], COLOURS[i], '4 3')
            for i, a in enumerate(('roll', 'pitch', 'yaw'))
        ]
    plots = [
        line_plot(
            'attitude in LVLH: 3-2-1 Cardan angles, reconstructed and predicted (dashed)',
            'deg',
            t_s,
            series,
        ),
        _timeline(res, doc, t0),
    ]
    for key, label in (
        ('truth', 'truth'),
        ('prediction', f'{res.prediction_name} prediction'),
        ('onboard', 'onboard estimate'),
    ):
        c = res.comparisons.get(key)
        if c is None:
            continue
        ct = (c.t_ns - t0) * 1e-9
        err = np.degrees(c.error)
        band = (ct, np.degrees(3 * np.max(c.sigma, axis=1))) if key == 'truth' else None
        plots.append(
            line_plot(
                f'attitude error against {label} (body axes)', 'deg', ct,
                [(f'{a}', err[:, i], COLOURS[i]) for i, a in enumerate(('x', 'y', 'z'))], band,
            )
        )  # fmt: skip
    plots.append(
        line_plot(
            'smoother 3σ', 'deg', t_s, [(a, sig3[:, i], COLOURS[i]) for i, a in enumerate('xyz')]
        )
    )
    bias = res.smoothed.bias * 1e6
    plots.append(
        line_plot(
            'gyro bias (smoothed)',
            'µrad/s',
            t_s,
            [(a, bias[:, i], COLOURS[i]) for i, a in enumerate('xyz')],
        )
    )
    if res.plan is not None:
        pt = (res.plan.t_utc_ns - t0) * 1e-9
        dev = res.plan.deviation_lvlh
        plots.append(
            line_plot(
                'relative position: flown − planned, target LVLH', 'm', pt,
                [(a, dev[:, i], COLOURS[i]) for i, a in enumerate(('x', 'y', 'z'))],
            )
        )  # fmt: skip
    for name, innov in res.record.innovations.items():
        norm = np.degrees(np.linalg.norm(innov, axis=1))
        plots.append(line_plot(f'innovation {name}', 'deg', t_s, [(name, norm, COLOURS[4])]))
    rows = []
    for e in doc['events']:
        s = (e['start_ns'] - t0) * 1e-9
        rows.append(
            f'<tr><td><a href="#" data-jump="{s:.3f}">{s:.1f}</a></td><td>{(e["end_ns"] - t0) * 1e-9:.1f}</td>'
            f'<td class="l sev-{e["severity"]}">{e["severity"]}</td><td class="l">{html.escape(e["kind"])}</td>'
            f'<td class="l">{html.escape(", ".join(e["channels"]))}</td><td class="l">{html.escape(e["message"])}</td></tr>'
        )
    events = (
        '<table><tr><th>start s</th><th>end s</th><th class="l">severity</th><th class="l">kind</th><th class="l">channels</th><th class="l">what</th></tr>'
        + ''.join(rows)
        + '</table>'
        if rows
        else '<p>No event above threshold.</p>'
    )

    def fmt(x, spec):
        return '' if x is None else format(x, spec)

    def pct(x):
        return '' if x is None else f'{100 * x:.2f} %'

    srows = ''.join(
        f'<tr><td class="l">{html.escape(n)}</td><td class="l">{html.escape(s["topic"])}</td><td>{s["count"]}</td>'
        f'<td>{s["rate_hz"]:.2f}</td><td>{s.get("accepted", "")}</td><td>{s.get("rejected_gate", "")}</td>'
        f'<td>{fmt(s.get("residual_rms_deg"), ".4f")}</td></tr>'
        for n, s in doc['sensors'].items()
    )
    # the smoother's 3σ judges the smoother against the truth only: another estimate's error
    # (prediction, onboard) is judged against the pointing requirement instead (the verdict)
    crows = ''.join(
        f'<tr><td class="l">{html.escape(k)}</td><td>{fmt(c["angle_deg"]["rms"], ".4f")}</td><td>{fmt(c["angle_deg"]["max"], ".4f")}</td>'
        + (
            f'<td>{pct(c["inside_3sigma"])}</td><td>{pct(c["inside_3sigma_axes"])}</td><td>{fmt(c["mean_nees"], ".2f")}</td></tr>'
            if k == 'truth'
            else '<td colspan="3" class="l">against the pointing requirement: see the verdict</td></tr>'
        )
        for k, c in doc['comparisons'].items()
    )
    found = ''.join(
        f'<li class="sev-{level}">{html.escape(text)}</li>'
        for level, text in verdict(doc, float(res.inputs.events['pointing_error_deg']))
    )
    outages = ''.join(
        f'<li>{html.escape(o["channel"])}: {o["reason"]}, {(o["start_ns"] - t0) * 1e-9:.1f} s for {o["duration_s"]:.1f} s</li>'
        for o in doc['expected_outages']
    )
    plan_html = _plan_table(doc['plan'], t0) if 'plan' in doc else ''
    p = doc['pass']
    damage = ''.join(f'<li>{html.escape(w)}</li>' for w in p['warnings'])
    damage_html = (
        f'<h2 class="sev-warning">Data lost or doubtful while reading the pass</h2><ul>{damage}</ul>'
        if damage
        else ''
    )
    readings = ''.join(
        f'<li>{html.escape(k)}: {html.escape(c["direction"])}, scalar {html.escape(c["scalar"])} '
        f'({html.escape(c["source"])}): {html.escape(c["detection"]["reason"])}</li>'
        for k, c in doc.get('conventions', {}).items()
    )
    readings += ''.join(
        f'<li>{html.escape(k)}: in frame {html.escape(m["frame"])}, turned into '
        f'{html.escape(m["body_frame"])} with its /tf_static mounting</li>'
        for k, m in doc.get('mountings', {}).items()
    )
    readings_html = f'<h2>Attitude streams read as</h2><ul>{readings}</ul>' if readings else ''
    mis = ''.join(
        f'<tr><td class="l">{html.escape(k)}</td><td>{m["angle_deg"]:.3f}</td><td>'
        + ', '.join(
            f'{x:+.3f} ± {sg:.3f}' for x, sg in zip(m['rotvec_deg'], m['sigma_deg'], strict=True)
        )
        + f'</td><td>{m["readings"]}</td><td>{"yes" if m["applied"] else "no"}</td></tr>'
        for k, m in doc.get('misalignments', {}).items()
    )
    readings_html += (
        '<h2>Sensor misalignment against the body</h2><table><tr><th class="l">sensor</th>'
        '<th>angle deg</th><th>rotation vector x, y, z deg (1σ)</th><th>readings</th>'
        f'<th>taken out</th></tr>{mis}</table>'
        if mis
        else ''
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>marmotte replay: {html.escape(p['mission'])}</title>
<style>{CSS}</style></head><body>
<h1>Replay of {html.escape(Path(p['file']).name)} ({html.escape(p['mission'])})</h1>
<p>{p['duration_s']:.1f} s from {html.escape(_iso(p['start_ns']))}, {p['filter_steps']} filter steps, format {html.escape(p['format'])}.
Times below are seconds from the start. Drag across a plot to zoom; double-click to reset.</p>
<h2>Verdict</h2><ul class="verdict">{found}</ul>
{damage_html}
<h2>Events</h2>{events}
<h2>Expected outages</h2><ul>{outages or '<li>none</li>'}</ul>
<h2>Attitude error</h2><table><tr><th class="l">against</th><th>RMS deg</th><th>max deg</th><th>inside 3σ ellipsoid</th><th>inside 3σ every axis</th><th>mean NEES</th></tr>{crows}</table>
<p>Against the truth a consistent smoother has 99.73 % of epochs inside its 3σ ellipsoid, 99.19 % inside ±3σ on every axis at once, and a mean NEES of 3.</p>
{plan_html}
{readings_html}
<h2>Sensors</h2><table><tr><th class="l">stream</th><th class="l">topic</th><th>count</th><th>Hz</th><th>accepted</th><th>gated</th><th>residual RMS deg</th></tr>{srows}</table>
<h2>Plots</h2>
{''.join(plots)}
<script>{ZOOM_JS}</script>
</body></html>
"""


def _plan_table(plan: dict[str, Any], t0_ns: int) -> str:
    """The impulses planned and executed, and the predicted miss."""
    rows = []
    for imp in plan['impulses']:
        planned = np.linalg.norm(imp['planned_dv_lvlh_m_s'])
        if imp['observed']:
            flown = (
                f'<td>{(imp["executed_t_ns"] - t0_ns) * 1e-9:.1f}</td><td>{np.linalg.norm(imp["executed_dv_lvlh_m_s"]):.4f}</td>'
                f'<td>{100 * imp["magnitude_ratio"]:.1f} %</td><td>{imp["direction_error_deg"]:.2f}</td>'
            )
        else:
            flown = '<td colspan="4" class="l">not observable (no data after it)</td>'
        rows.append(
            f'<tr><td>{imp["index"]}</td><td>{(imp["planned_t_ns"] - t0_ns) * 1e-9:.1f}</td><td>{planned:.4f}</td>{flown}</tr>'
        )
    miss = plan['predicted_miss_lvlh']
    return (
        '<h2>Plan</h2><table><tr><th>impulse</th><th>planned s</th><th>planned m/s</th>'
        '<th>executed s</th><th>executed m/s</th><th>ratio</th><th>direction error deg</th></tr>'
        + ''.join(rows)
        + '</table>'
        + f"<p>Predicted miss at the plan's end (LVLH): position [{miss[0]:.1f}, {miss[1]:.1f}, {miss[2]:.1f}] m, "
        f'velocity [{miss[3]:.4f}, {miss[4]:.4f}, {miss[5]:.4f}] m/s; {100 * plan["outside_box_fraction"]:.1f} % '
        'of the navigation outside the terminal box.</p>'
    )


def _iso(t_ns: int) -> str:
    from datetime import UTC, datetime

    return datetime.fromtimestamp(t_ns // 10**9, UTC).strftime('%Y-%m-%dT%H:%M:%SZ')


def write_report(res: ReplayResult, doc: dict[str, Any], path: Path) -> Path:
    """``report.html``, atomically."""
    with atomic_output(path, 'w') as handle:
        handle.write(report_html(res, doc))
    return path


OUTPUT_STEPS = 6


def write_outputs(
    res: ReplayResult, out: Path, progress: Callable[[str], None] | None = None
) -> dict[str, Path]:
    """All outputs into ``out`` (created if needed), then their manifest.

    The manifest: ``replay.outputs.output_set``; ``progress`` is told each step.
    """
    step = progress or (lambda _msg: None)
    out.mkdir(parents=True, exist_ok=True)
    run_id = new_run_id()
    begin_output_set(out)  # a set without its manifest is incomplete until the last file
    step('summary.json')
    doc = summary(res)
    doc['run_id'] = run_id
    written = {'summary': write_summary(doc, out / 'summary.json')}
    step('replay.mcap')
    counts = write_replay_mcap(res, out / 'replay.mcap')
    written['mcap'] = out / 'replay.mcap'
    step('foxglove-layout.json')
    written['layout'] = write_foxglove_layout(sorted(counts), out / 'foxglove-layout.json')
    step('attitude.aem')
    written['aem'] = write_attitude_aem(res, out / 'attitude.aem')
    if isinstance(res.predictor, AttitudeTimeline):  # the plan, leg by leg, for flight dynamics
        written['predicted_aem'] = write_predicted_aem(res, out / 'predicted.aem')
    step('report.html')
    written['report'] = write_report(res, doc, out / 'report.html')
    step('console.json')
    written['console'] = write_console_series(res, out / 'console.json')
    finish_output_set(out, run_id, written)
    return written


__all__ = [
    'OUTPUT_STEPS',
    'SCHEMA_VERSION',
    'report_html',
    'summary',
    'write_attitude_aem',
    'write_outputs',
    'write_report',
    'write_summary',
]
