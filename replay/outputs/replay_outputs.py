"""What ``marmotte replay`` writes into its output directory, each file atomically.

- ``summary.json``: pass span, per-sensor statistics, error statistics against each
  comparison (prediction, truth, onboard estimate), gyro bias, events and expected outages;
  its JSON Schema is ``docs/summary.schema.json``.
- ``replay.mcap``: frames, poses, residuals, errors, bias and events for Foxglove, Lichtblick
  and Rerun (``replay.outputs.replay_mcap``).
- ``attitude.aem``: CCSDS AEM v2 (KVN) of the smoothed attitude with its rates, GCRF to body.
- ``console.json``: the time series thinned for ``marmotte serve``'s console
  (``replay.outputs.console_series``).
- ``foxglove-layout.json``: a Foxglove and Lichtblick layout over ``replay.mcap``.
- ``predicted.aem``: with an attitude timeline, the plan's attitude, one segment per leg
  (``replay.outputs.aem_outputs``).
- ``report.html``: one self-contained page, verdict first, plots through plotly
  (``replay.outputs.report_page``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.atomic import atomic_output
from replay.analysis.replay_types import ReplayResult
from replay.outputs.aem_outputs import write_attitude_aem, write_predicted_aem
from replay.outputs.console_series import write_console_series
from replay.outputs.foxglove_layout import write_foxglove_layout
from replay.outputs.output_set import begin_output_set, finish_output_set, new_run_id
from replay.outputs.pass_figures import figures_json, pass_figures
from replay.outputs.replay_mcap import write_replay_mcap
from replay.outputs.report_page import write_report
from replay.prediction.attitude_timeline import AttitudeTimeline
from sensors.timescales import utc_text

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


def _sensor_summary(res: ReplayResult) -> dict[str, Any]:
    """Per stream (the gyro first): topic, kind, count, rate, span; per sensor its acceptance."""
    from reconstruct.attitude_filter import (
        REASON_ACCEPTED,
        REASON_DISTURBED,
        REASON_GATED,
        REASON_REINIT,
    )

    rec = res.record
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
    return sensors


def _comparison_summary(res: ReplayResult) -> dict[str, Any]:
    """Per comparison: error statistics (deg) and, against the smoother's covariance, NEES."""
    comparisons = {}
    for key, c in res.comparisons.items():
        comparisons[key] = {
            'count': int(c.t_ns.size),
            'angle_deg': _stats(np.degrees(c.angle)),
            'per_axis_rms_deg': (
                np.degrees(np.sqrt(np.mean(c.error**2, axis=0))).tolist()
                if c.t_ns.size
                else [None, None, None]
            ),
            'inside_3sigma': c.inside_3sigma,
            'inside_3sigma_axes': c.inside_3sigma_axes,
            'mean_nees': float(np.mean(c.nees)) if c.t_ns.size else float('nan'),
        }
    if res.prediction_name:
        comparisons['prediction']['law'] = res.prediction_name
    return comparisons


def _setpoint_summary(res: ReplayResult) -> dict[str, Any]:
    """The three-setpoint solutions: control sensors, epochs, status counts."""
    from reconstruct.status import SolutionStatus

    series = res.setpoints.series
    counts = np.bincount(series.status, minlength=len(SolutionStatus))
    return {
        'control': list(series.sensors),
        'epochs': int(series.t_ns.size),
        'status_counts': {st.name.lower(): int(counts[st]) for st in SolutionStatus},
        'bias_removed': list(res.setpoints.bias_removed),
        'observability': _observability(series),
    }


#: A condition number above this amplifies the sensors' noise tenfold into attitude error.
WEAK_CONDITION = 10.0


def _observability(series: Any) -> dict[str, Any]:
    """The solutions' smallest σ3, median and largest condition, epochs beyond WEAK_CONDITION."""
    cond = series.condition
    known = np.isfinite(cond)
    if not known.any():
        return {
            'sigma3_min': None,
            'condition_median': None,
            'condition_max': None,
            'weak_epochs': 0,
        }
    return {
        'sigma3_min': float(np.nanmin(series.singular[:, 2])),
        'condition_median': float(np.median(cond[known])),
        'condition_max': float(cond[known].max()),
        'weak_epochs': int((cond[known] > WEAK_CONDITION).sum()),
    }


def summary(res: ReplayResult) -> dict[str, Any]:
    """The ``summary.json`` document (angles in degrees, rates in rad/s, times UTC ns)."""
    sm, t = res.smoothed, res.fi.t_ns
    sensors = _sensor_summary(res)
    comparisons = _comparison_summary(res)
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
    if res.modes is not None:
        doc['modes'] = res.modes.as_dict()
    if res.setpoints is not None:
        doc['setpoint_solutions'] = _setpoint_summary(res)
    return with_utc(json.loads(json.dumps(doc, default=float).replace('NaN', 'null')))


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
            out[k[:-3] + '_utc'] = utc_text(v, 9)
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
    # a channel without a message is not in the file: no panel may name it
    written_topics = sorted(t for t, n in counts.items() if n > 0)
    written['layout'] = write_foxglove_layout(written_topics, out / 'foxglove-layout.json')
    step('attitude.aem')
    written['aem'] = write_attitude_aem(res, out / 'attitude.aem')
    if isinstance(res.predictor, AttitudeTimeline):  # the plan, leg by leg, for flight dynamics
        written['predicted_aem'] = write_predicted_aem(res, out / 'predicted.aem')
    step('report.html')
    figures = figures_json(pass_figures(res, doc))  # the report's and the console's
    written['report'] = write_report(res, doc, out / 'report.html', figures)
    step('console.json')
    written['console'] = write_console_series(res, doc, out / 'console.json', figures)
    finish_output_set(out, run_id, written)
    return written


__all__ = [
    'OUTPUT_STEPS',
    'SCHEMA_VERSION',
    'summary',
    'write_outputs',
    'write_summary',
]
