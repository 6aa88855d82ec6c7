"""Events of a replayed pass: what departed from what was expected, and when.

Detectors (thresholds from the mission's ``[events]`` table):
- ``sensor_dropout``: a stream's gap longer than ``dropout_factor`` nominal periods, unless
  geometry explains it (a sun sensor in eclipse, a star tracker with the Sun in its exclusion
  cone, a target outside the sensor's field of view): those are listed as expected outages,
  not events.
- ``time_jump``: the log time minus the header stamp changes by more than
  ``time_jump_s`` between consecutive messages (a recorder clock jump), and header stamps
  that go backwards or repeat.
- ``stuck_sensor``: ``stuck_samples`` or more consecutive identical readings.
- ``bias_step``: a step in the gyro bias larger than ``bias_step_rad_s``, found against the
  quaternion sensor before filtering (``replay.analysis.gyro_bias_steps``; the filter then re-opens its
  bias covariance there).
- ``outlier_burst``: ``burst_count`` or more measurements of one sensor rejected by the χ²
  gate within ``burst_window_s`` (folded into a ``stuck_sensor`` event of that sensor when
  they fall within it: one fault, one event).
- ``filter_lockout``: the most precise sensor's readings all rejected by the χ² gate for
  ``[filter] lockout_s``; the filter tested the drift hypothesis and recovered (the drift
  it corrected is in the event).
- ``filter_reinitialized``: with ``[filter] reinit_after_s`` set, the filter accepted no
  reading for that long (a gap in every sensor, or a divergence: all rejected) and restarted
  its attitude from a deterministic solution; the event says how far it had drifted.
- ``pointing_error``: the reconstructed attitude departs from the prediction by more than
  ``pointing_error_deg``.
- ``rate_step``: with ``rate_step_rad_s`` set, a step of the star tracker's body rate away
  from the predicted rate (a gas jet that delivered the wrong impulse).
- ``solution_ambiguity``, ``branch_change``: with a ``[reconstruct]``, runs of ambiguous
  three-setpoint solutions, and solutions off the smoothed attitude by more than
  ``branch_change_deg`` (``replay.analysis.setpoint_solutions``).
- ``transition_missed``, ``late_transition``, ``slew_limit``: with a ``[prediction] timeline``,
  a leg after a slew whose error never settles within ``pointing_error_deg``, a slew dated on
  the data more than ``transition_late_s`` off its plan, and a slew flown beyond its rate or
  acceleration limit (``replay.analysis.timeline_comparison``).
- ``impulse_misexecuted``, ``plan_deviation``, ``predicted_miss``: with a ``[plan]``, the
  relative navigation against the guidance plan (``replay.guidance.plan_comparison``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from ingest.mission import Mission
from replay.analysis.mission_tables import reference_direction
from replay.analysis.timeline_comparison import slew_limit_events, transition_events
from replay.shared.events import Event, Severity, intervals
from sensors.quaternions import rotate_xyzw
from sensors.scene import Scene
from sensors.targets import in_eclipse

if TYPE_CHECKING:
    from replay.analysis.replay_types import ReplayResult

DEFAULTS = {
    'pointing_error_deg': 0.5,
    'transition_late_s': 5.0,
    'bias_step_rad_s': 5e-5,
    'bias_window_s': 60.0,
    'dropout_factor': 5.0,
    'time_jump_s': 0.2,
    'stuck_samples': 10,
    'burst_count': 5,
    'burst_window_s': 10.0,
    'rate_step_rad_s': 0.0,  # off unless the mission sets it
    'ambiguity_samples': 3,
    'branch_change_deg': 5.0,
}


def event_settings(mission: Mission) -> dict[str, float]:
    """The ``[events]`` thresholds of a mission file over ``DEFAULTS`` (unknown keys refused)."""
    table = dict(mission.raw.get('events') or {})
    unknown = set(table) - set(DEFAULTS)
    if unknown:
        key = sorted(unknown)[0]
        raise MissionConfigError(
            mission.path, f'[events] {key}', f'one of {sorted(DEFAULTS)}', repr(key)
        )
    return {**DEFAULTS, **{k: float(v) for k, v in table.items()}}


def _s(res: ReplayResult, t_ns: int) -> float:
    return (t_ns - int(res.fi.t_ns[0])) * 1e-9


def dropouts(res: ReplayResult, cfg: dict) -> tuple[list[Event], list[dict]]:
    """Gaps of every stream the replay uses; geometric outages set apart.

    A stream silent from the start of the pass or until its end has a gap there too, and a
    filter sensor with no message at all in the log is a gap over the whole pass.
    """
    events, expected = [], []
    lo_pass, hi_pass = int(res.fi.t_ns[0]), int(res.fi.t_ns[-1])
    lo, hi = lo_pass, hi_pass
    for spec in res.inputs.absent:
        why = _explained(res, spec, lo, hi)
        entry = {'channel': spec.name, 'start_ns': lo, 'end_ns': hi, 'duration_s': (hi - lo) * 1e-9}
        if why:
            expected.append({**entry, 'reason': why})
            continue
        topic = res.inputs.mission.streams[spec.name].topic
        events.append(
            Event(
                'sensor_dropout', lo, hi, Severity.WARNING, (topic,),
                f'{spec.name}: no message on {topic} in the whole pass', {'duration_s': (hi - lo) * 1e-9},
            )
        )  # fmt: skip
    specs = {s.name: s for s in res.inputs.sensors}
    names = [res.inputs.gyro, *specs]
    for name in names:
        stream = res.inputs.recorded[name]
        t, _ = res.inputs.values(name)
        if t.size < 3:
            continue
        period = float(np.median(np.diff(t)))
        # the gaps between readings, and the silences before the first and after the last
        edges = np.r_[min(int(t[0]), lo_pass), t, max(int(t[-1]), hi_pass)]
        for i in np.flatnonzero(np.diff(edges) > cfg['dropout_factor'] * period):
            lo, hi = int(edges[i]), int(edges[i + 1])
            why = _explained(res, specs.get(name), lo, hi)
            entry = {'channel': name, 'start_ns': lo, 'end_ns': hi, 'duration_s': (hi - lo) * 1e-9}
            if why:
                expected.append({**entry, 'reason': why})
                continue
            events.append(
                Event(
                    'sensor_dropout', lo, hi, Severity.WARNING, (stream.source.topic,),
                    f'{name}: no reading for {(hi - lo) * 1e-9:.1f} s from {_s(res, lo):.1f} s',
                    {'duration_s': (hi - lo) * 1e-9, 'nominal_period_s': period * 1e-9},
                )
            )  # fmt: skip
    return events, expected


def _explained(res: ReplayResult, spec, lo: int, hi: int) -> str | None:
    """Why a gap is expected, or None.

    The reasons: ``eclipse``, ``sun in exclusion cone``, ``target outside the field of view``.
    """
    if spec is None:
        return None
    inner = np.arange(lo, hi, 1_000_000_000, dtype=np.int64)[1:]
    if inner.size == 0:
        return None
    scene = Scene.from_orbit(res.inputs.orbit, inner)
    if spec.eclipses and np.mean(in_eclipse(scene)) >= 0.9:
        return 'eclipse'
    if spec.boresight is not None and spec.sun_exclusion_deg is not None:
        q, _ = _attitude_at(res, inner)
        sun_b = rotate_xyzw(q, scene.sun_gcrf - scene.r_gcrf)
        bore = np.asarray(spec.boresight) / np.linalg.norm(spec.boresight)
        ang = np.degrees(np.arccos(np.clip(sun_b @ bore / np.linalg.norm(sun_b, axis=1), -1, 1)))
        # the margin covers the attitude's uncertainty and the tracker's own hysteresis
        if np.mean(ang < spec.sun_exclusion_deg + 1.0) >= 0.9:
            return 'sun in exclusion cone'
    if spec.field_of_view_deg is not None and spec.target is not None:
        if spec.target == 'magnetic_field':
            return None  # a field is not a target a field of view hides
        q, _ = _attitude_at(res, inner)
        seen = rotate_xyzw(q, reference_direction(spec, scene))
        bore = np.asarray(spec.boresight) / np.linalg.norm(spec.boresight)
        ang = np.degrees(np.arccos(np.clip(seen @ bore, -1, 1)))
        if np.mean(ang > spec.field_of_view_deg - 1.0) >= 0.9:
            return 'target outside the field of view'
    return None


def orbit_gaps(res: ReplayResult) -> list[dict]:
    """The gaps of an orbit stream longer than its ``max_gap_s``, as expected outages.

    No orbit there, so the sensors whose reference needs one were not used: not an error.
    """
    gaps = getattr(res.inputs.orbit, 'gaps_ns', None)
    if not gaps:
        return []
    table = res.inputs.mission.raw.get('orbit') or {}
    name = str(table.get('stream', 'orbit'))
    lo, hi = int(res.fi.t_ns[0]), int(res.fi.t_ns[-1])
    out = []
    for a, b in gaps:
        a, b = max(a, lo), min(b, hi)
        if b > a:
            out.append({
                'channel': name, 'start_ns': a, 'end_ns': b, 'duration_s': (b - a) * 1e-9,
                'reason': 'no orbit',
            })  # fmt: skip
    return out


def _attitude_at(res: ReplayResult, t_ns: NDArray[np.int64]):
    from replay.prediction.attitude_provider import interpolate_attitude

    return interpolate_attitude(res.fi.t_ns, res.smoothed.q, t_ns, method='LINEAR')


def time_anomalies(res: ReplayResult, cfg: dict) -> list[Event]:
    """Recorder clock jumps (log − header offset steps) and header stamps out of order."""
    events = []
    for name, stream in res.inputs.recorded.streams.items():
        if stream.header_stamp_ns is None or len(stream) < 2:
            continue
        order = np.argsort(stream.header_stamp_ns, kind='stable')
        head = stream.header_stamp_ns[order]
        offset = (stream.log_time_ns[order] - head) * 1e-9
        jumps = np.flatnonzero(np.abs(np.diff(offset)) > cfg['time_jump_s'])
        for i in jumps:
            t = int(head[i + 1])
            events.append(
                Event(
                    'time_jump', t, t, Severity.WARNING, (stream.source.topic,),
                    f'{name}: recorder clock jumped by {offset[i + 1] - offset[i]:+.3f} s at {_s(res, t):.1f} s '
                    '(log time against header stamp)',
                    {'jump_s': float(offset[i + 1] - offset[i])},
                )
            )  # fmt: skip
        dup = int(np.count_nonzero(np.diff(head) == 0))
        if dup:
            t = int(head[np.flatnonzero(np.diff(head) == 0)[0]])
            events.append(
                Event(
                    'time_anomaly', t, int(head[-1]), Severity.WARNING, (stream.source.topic,),
                    f'{name}: {dup} repeated header stamps', {'duplicates': dup},
                )
            )  # fmt: skip
    return events


def stuck_sensors(res: ReplayResult, cfg: dict) -> list[Event]:
    """Runs of identical consecutive readings."""
    events = []
    for spec in res.inputs.sensors:
        stream = res.inputs.recorded[spec.name]
        t, v = res.inputs.values(spec.name)
        if t.size < 2:
            continue
        same = np.all(v[1:] == v[:-1], axis=1)
        for a, b in intervals(same):
            count = b - a + 2
            if count >= cfg['stuck_samples']:
                events.append(
                    Event(
                        'stuck_sensor', int(t[a]), int(t[b + 1]), Severity.WARNING, (stream.source.topic,),
                        f'{spec.name}: {count} identical readings for {(t[b + 1] - t[a]) * 1e-9:.1f} s from {_s(res, int(t[a])):.1f} s',
                        {'samples': int(count)},
                    )
                )  # fmt: skip
    return events


def bias_steps(res: ReplayResult, cfg: dict) -> list[Event]:
    """The gyro bias steps the replay found (``replay.analysis.gyro_bias_steps``) as events."""
    t0 = int(res.fi.t_ns[0])
    topic = res.inputs.recorded[res.inputs.gyro].source.topic
    return [
        Event(
            'bias_step', st.t_ns, st.t_ns, Severity.ALARM, (topic,),
            f'gyro bias step of {np.linalg.norm(st.step_rad_s) * 1e6:.1f} µrad/s at {(st.t_ns - t0) * 1e-9:.1f} s '
            f'([{", ".join(f"{x * 1e6:.1f}" for x in st.step_rad_s)}] µrad/s, noise {st.noise_rad_s * 1e6:.1f} µrad/s)',
            {'step_rad_s': st.step_rad_s.tolist(), 'noise_rad_s': st.noise_rad_s},
        )
        for st in res.bias_steps
    ]  # fmt: skip


def filter_reinitializations(res: ReplayResult, cfg: dict) -> list[Event]:
    """The filter's restarts from a deterministic solution (``FilterSettings.reinit_after_s``)."""
    from reconstruct.attitude_filter import REASON_REINIT
    from replay.analysis.attitude_comparison import attitude_error

    rec = res.record
    after_s = res.inputs.settings.reinit_after_s or 0.0
    events = []
    for k in rec.reinitialized:
        used = [n for n in rec.decision if rec.decision[n][k] >= 0]
        reset = any(rec.decision[n][k] == REASON_REINIT for n in used)
        topics = tuple(
            res.inputs.recorded[n].source.topic for n in used if n in res.inputs.recorded
        )
        t = int(rec.t_ns[k])
        # how far the filter had drifted: its propagated attitude against the solution
        jump = attitude_error(rec.q_pred[k : k + 1], rec.q[k : k + 1])[0]
        events.append(
            Event(
                'filter_reinitialized', t, t, Severity.WARNING, topics,
                f'filter re-initialized at {_s(res, t):.1f} s from {", ".join(used)} after '
                f'{after_s:.0f} s without an accepted reading: it had drifted '
                f'{np.degrees(np.linalg.norm(jump)):.3f}°'
                + (' (its state restarted from the solution)' if reset else ''),
                {'jump_deg': float(np.degrees(np.linalg.norm(jump))), 'sensors': used,
                 'restarted': reset},
            )
        )  # fmt: skip
    return events


def filter_lockouts(res: ReplayResult, cfg: dict) -> list[Event]:
    """The filter kept off its most precise sensor by its own gate, and recovered.

    ``FilterSettings.lockout_s``: the stretch, and the drift the recovery corrected.
    """
    del cfg
    rec = res.record
    events = []
    for lk in rec.lockouts:
        lo, hi = int(rec.t_ns[lk['since']]), int(rec.t_ns[lk['epoch']])
        name = lk['sensor']
        topics = (res.inputs.recorded[name].source.topic,) if name in res.inputs.recorded else ()
        drift = float(np.degrees(lk['drift_rad']))
        events.append(
            Event(
                'filter_lockout', lo, hi, Severity.WARNING, topics,
                f'{name}: every reading rejected for {lk["rejected_for_s"]:.0f} s from '
                f'{_s(res, lo):.1f} s while the filter had drifted {drift:.3f}° from it; '
                'the stretch filtered again with its readings',
                {'drift_deg': drift, 'rejected_for_s': float(lk['rejected_for_s']), 'sensor': name},
            )
        )  # fmt: skip
    return events


def outlier_bursts(res: ReplayResult, cfg: dict) -> list[Event]:
    """Bursts of χ²-gated measurements per sensor."""
    from reconstruct.attitude_filter import REASON_GATED

    events = []
    t = res.fi.t_ns
    window = round(cfg['burst_window_s'] * 1e9)
    for spec in res.inputs.sensors:
        gated = res.record.decision[spec.name] == REASON_GATED
        idx = np.flatnonzero(gated)
        if idx.size < cfg['burst_count']:
            continue
        tg = t[idx]
        # number of rejections in the window starting at each rejection
        ends = np.searchsorted(tg, tg + window, side='right')
        dense = (ends - np.arange(tg.size)) >= cfg['burst_count']
        flag = np.zeros(t.size, bool)
        for i in np.flatnonzero(dense):
            flag[idx[i] : idx[ends[i] - 1] + 1] = True
        for a, b in intervals(flag):
            count = int(np.count_nonzero(gated[a : b + 1]))
            events.append(
                Event(
                    'outlier_burst', int(t[a]), int(t[b]), Severity.WARNING,
                    (res.inputs.recorded[spec.name].source.topic,),
                    f'{spec.name}: {count} measurements rejected by the χ² gate in {(t[b] - t[a]) * 1e-9:.1f} s',
                    {'rejected': count},
                )
            )  # fmt: skip
    return events


def pointing_errors(res: ReplayResult, cfg: dict) -> list[Event]:
    """Intervals where the reconstruction departs from the prediction beyond the threshold."""
    cmp = res.comparisons.get('prediction')
    if cmp is None:
        return []
    limit = np.radians(cfg['pointing_error_deg'])
    angle = cmp.angle
    events = []
    for a, b in intervals(angle > limit):
        events.append(
            Event(
                'pointing_error', int(cmp.t_ns[a]), int(cmp.t_ns[b]), Severity.ALARM, ('reconstructed', 'predicted'),
                f'attitude {np.degrees(angle[a : b + 1].max()):.3f}° from the {res.prediction_name} prediction '
                f'(threshold {cfg["pointing_error_deg"]}°)',
                {'max_deg': float(np.degrees(angle[a : b + 1].max()))},
            )
        )  # fmt: skip
    return events


def rate_steps(res: ReplayResult, cfg: dict) -> list[Event]:
    """Steps of the body rate away from the predicted rate, seen by the quaternion sensor.

    The star tracker's attitude minus the prediction drifts smoothly while the spacecraft
    follows its law; a jet that delivers the wrong impulse (or a leak, a collision) bends it
    (``replay.analysis.slope_changes``). Independent of the gyro, so a gyro bias step does not show
    here; the gyro then dates the step within a sample.
    """
    from replay.analysis.gyro_bias_steps import mean_change_point
    from replay.analysis.slope_changes import detect_slope_changes
    from sensors.quaternions import compose_xyzw, rotvec_from_xyzw

    quat = [s for s in res.inputs.sensors if s.kind == 'quaternion']
    if cfg['rate_step_rad_s'] <= 0 or not quat or res.predictor is None:
        return []
    t_q, q = res.inputs.values(quat[0].name)
    if t_q.size < 8:
        return []
    predicted = res.predictor.attitude(t_q).body_from_gcrf_xyzw
    conj = np.array([-1.0, -1.0, -1.0, 1.0])
    error = -rotvec_from_xyzw(compose_xyzw(q[:, :4], predicted * conj))
    stream = res.inputs.recorded[quat[0].name]
    t_g, w_g = res.inputs.values(res.inputs.gyro)
    events = []
    for st in detect_slope_changes(
        t_q, error, window_s=cfg['bias_window_s'], threshold_rad_s=cfg['rate_step_rad_s']
    ):
        # The tracker's lines place the step within a few readings (seconds, about the
        # boresight); the gyro's samples ±10 s around it, less the predicted rate, place it
        # within a sample. Its bias is constant
        # over the few seconds and leaves the split where it is.
        near = np.flatnonzero(np.abs(t_g - st.t_ns) <= 10e9)
        if near.size >= 8:
            j, _ = mean_change_point(w_g[near] - res.predictor.attitude(t_g[near]).omega_body)
            st = replace(st, t_ns=int(t_g[near[j]]))
        size = float(np.linalg.norm(st.step_rad_s))
        arcsec = np.degrees(st.step_rad_s) * 3600
        events.append(
            Event(
                'rate_step', st.t_ns, st.t_ns, Severity.ALARM, (stream.source.topic, 'predicted'),
                f'body rate stepped by {np.degrees(size) * 3600:.1f}″/s away from the {res.prediction_name} prediction '
                f'at {_s(res, st.t_ns):.1f} s ({np.round(arcsec, 1).tolist()} ″/s, body axes)',
                {'step_rad_s': st.step_rad_s.tolist(), 'noise_rad_s': st.noise_rad_s},
            )
        )  # fmt: skip
    return events


def solution_events(res: ReplayResult, cfg: dict) -> list[Event]:
    """Runs of ambiguous three-setpoint solutions, and the resolution leaving the filter's branch."""
    from reconstruct.status import SolutionStatus

    sol = res.setpoints
    if sol is None:
        return []
    series, names = sol.series, ', '.join(sol.series.sensors)
    events = []
    for a, b in intervals(series.status == SolutionStatus.AMBIGUOUS):
        if b - a + 1 < cfg['ambiguity_samples']:
            continue
        events.append(
            Event(
                'solution_ambiguity', int(series.t_ns[a]), int(series.t_ns[b]), Severity.WARNING,
                tuple(series.sensors),
                f'{b - a + 1} epochs with up to {int(series.candidates[a : b + 1].max())} attitudes meeting the '
                f'setpoints of {names} from {_s(res, int(series.t_ns[a])):.1f} s',
                {'epochs': b - a + 1, 'max_candidates': int(series.candidates[a : b + 1].max())},
            )
        )  # fmt: skip
    c = sol.comparison
    off = np.degrees(c.angle) > cfg['branch_change_deg']
    for a, b in intervals(off):
        events.append(
            Event(
                'branch_change', int(c.t_ns[a]), int(c.t_ns[b]), Severity.WARNING,
                tuple(series.sensors),
                f'three-setpoint solution {np.degrees(c.angle[a : b + 1].max()):.1f}° from the smoothed attitude '
                f'from {_s(res, int(c.t_ns[a])):.1f} s: another branch of {names}',
                {'max_deg': float(np.degrees(c.angle[a : b + 1].max()))},
            )
        )  # fmt: skip
    return events


def convention_events(res: ReplayResult, cfg: dict) -> list[Event]:
    """Attitude streams whose declared reading the gyro contradicts, or fits no reading."""
    del cfg
    events = []
    t = res.inputs.recorded
    for name, conv in res.inputs.conventions.items():
        det = conv.detection
        if not (conv.contradicted or (det.evidence and not det.fits)):
            continue
        ts, topic = t[name].t_ns, t[name].source.topic
        what = (
            f'declared {conv.direction}, scalar {conv.scalar}; the gyro says {det.direction}, '
            f'scalar {det.scalar}'
            if conv.contradicted
            else f'read as {conv.direction}, scalar {conv.scalar}'
        )
        events.append(
            Event(
                'convention_mismatch', int(ts.min()), int(ts.max()), Severity.WARNING, (topic,),
                f'{name}: {what}: {det.reason}',
                {'declared': conv.declared, 'used': [conv.direction, conv.scalar],
                 'detected': [det.direction, det.scalar],
                 'scatter_rad_s': [e.scatter_rad_s for e in det.evidence]},
            )
        )  # fmt: skip
    return events


def find_events(res: ReplayResult) -> tuple[list[Event], list[dict]]:
    """Every detector's events, in time order, and the expected (geometric) outages."""
    cfg = res.inputs.events
    drops, expected = dropouts(res, cfg)
    expected += orbit_gaps(res)
    events = [
        *drops,
        *time_anomalies(res, cfg),
        *stuck_sensors(res, cfg),
        *bias_steps(res, cfg),
        *outlier_bursts(res, cfg),
        *filter_reinitializations(res, cfg),
        *filter_lockouts(res, cfg),
        *pointing_errors(res, cfg),
        *rate_steps(res, cfg),
        *solution_events(res, cfg),
        *convention_events(res, cfg),
        *transition_events(res, res.legs),
        *slew_limit_events(res, res.legs),
        *(res.modes.events if res.modes is not None else []),
        *(res.plan.events if res.plan is not None else []),
    ]
    events = fold_explained_bursts(events)
    events.sort(key=lambda e: (e.start_ns, e.kind))
    return events, expected


def fold_explained_bursts(events: list[Event]) -> list[Event]:
    """Fold into a stuck sensor's event the bursts of rejections it explains.

    A stuck magnetometer's frozen readings are what the χ² gate rejects: one fault, so one
    event (the stuck one, with the rejections counted in it) rather than two alarms.
    """
    stuck = [e for e in events if e.kind == 'stuck_sensor']
    out, absorbed = [], {}
    for e in events:
        if e.kind == 'outlier_burst':
            cause = next(
                (i for i, st in enumerate(stuck)
                 if set(e.channels) & set(st.channels)
                 and e.start_ns >= st.start_ns and e.end_ns <= st.end_ns),
                None,
            )  # fmt: skip
            if cause is not None:
                absorbed[cause] = absorbed.get(cause, 0) + int(e.values.get('rejected', 0))
                continue
        out.append(e)
    for i, count in absorbed.items():
        st = stuck[i]
        folded = replace(
            st,
            message=f'{st.message}; the filter rejected {count} of them',
            values={**st.values, 'rejected': count},
        )
        out[out.index(st)] = folded
    return out


__all__ = ['DEFAULTS', 'event_settings', 'find_events', 'fold_explained_bursts']
