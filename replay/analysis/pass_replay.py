"""The main job: a recorded pass and its mission file → filtered and smoothed attitude, compared.

Stages (each a function, so tests and the console can use one alone):

1. ``load_replay_inputs``: the mission's streams (ingest), its orbit, its filter sensors
   (``replay.analysis.mission_tables`` reads and checks the tables).
2. ``filter_inputs``: the filter's time grid (every gyro epoch and every measurement epoch in
   the gyro's span; the gyro rate held from its last sample) and, per sensor, the measured
   directions in body axes with their reference directions in GCRF (Sun with parallax, the
   World Magnetic Model field at the spacecraft, nadir, a fixed direction). A dihedral pair's
   two angles enter as they are read, a star tracker's quaternion with its covariance (σ
   across the boresight and ``roll_sigma`` about it; ``reconstruct.filter_measurements``).
3. ``run_replay``: MEKF (attitude + gyro bias, χ² gating) and RTS smoother, prediction from
   the mission's law, comparison against truth and onboard estimate when the log has them,
   events (``replay.analysis.pass_events``).

Frames: attitudes are ``body_from_gcrf`` scalar-last quaternions; error vectors are rotation
vectors in body axes, rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from ingest.mission import load_mission, mission_layouts, read_mission_pass
from ingest.static_transforms import FrameTree, read_static_transforms
from reconstruct.attitude_filter import (
    DihedralPairMeasurements,
    QuaternionMeasurements,
    VectorMeasurements,
    first_deterministic_attitude,
    run_mekf,
)
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.gyro_sampling import rates_on_grid
from replay.analysis.attitude_comparison import Comparison, attitude_error
from replay.analysis.attitude_streams import (
    attitude_stream_names,
    direction_witness,
    read_attitude_stream,
)
from replay.analysis.gyro_bias_steps import BiasStep, detect_bias_steps, rate_residuals
from replay.analysis.misalignment_budget import misalignment_covariance
from replay.analysis.mission_orbit import mission_orbit
from replay.analysis.mission_schema import check_mission
from replay.analysis.mission_tables import (
    plan_settings,
    prediction_provider,
    reference_direction,
    sensor_specs,
)
from replay.analysis.mode_comparison import check_mode_channel, compare_modes
from replay.analysis.pass_events import event_settings
from replay.analysis.replay_types import FilterInputs, ReplayInputs, ReplayResult, sorted_values
from replay.analysis.sensor_alignment import corrected, sensor_misalignments
from replay.analysis.sensor_frames import mounting_of, rotate_into_body
from replay.analysis.setpoint_solutions import check_feed_filter
from replay.guidance.plan_comparison import PlanComparison, compare_plan_to_flight
from replay.prediction.attitude_provider import interpolate_attitude
from sensors.magnetic_field import bundled_wmm
from sensors.scene import Scene


def load_replay_inputs(log: Path | str, mission_path: Path | str) -> ReplayInputs:
    """Read the mission file and the streams it names from the log."""
    mission = load_mission(mission_path)
    check_mission(mission)
    gyro, sensors, settings = sensor_specs(mission)
    events = event_settings(mission)
    plan = plan_settings(mission)
    # Only the gyro is indispensable: a sensor silent for a whole pass is a finding
    # (sensor_dropout or an expected outage), not a reason to refuse the pass.
    recorded = read_mission_pass(log, mission, optional=set(mission.streams) - {gyro})
    check_mode_channel(mission, recorded)
    orbit = mission_orbit(mission, recorded, recorded[gyro].t_ns)
    absent = tuple(s for s in sensors if s.name not in recorded)
    sensors = tuple(s for s in sensors if s.name in recorded)
    inputs = ReplayInputs(
        mission, recorded, orbit, gyro, sensors, settings, mission.raw, events, plan, absent
    )
    check_columns(inputs)
    tree = read_static_transforms(log, mission_layouts(mission))
    mount_vector_streams(inputs, tree)
    read_attitude_streams(inputs, tree)
    check_feed_filter(inputs)
    return inputs


#: How many values a reading of each kind has.
_COLUMNS = {'vector': 3, 'dihedral_pair': 2, 'quaternion': 4}


def check_columns(inputs: ReplayInputs) -> None:
    """The gyro gives three rates, each sensor as many values as its kind reads.

    Raises:
        MissionConfigError: Naming the table and the stream, and the columns found.
    """
    wanted = [('[filter] gyro', inputs.gyro, 3, 'three rates (rad/s)')]
    wanted += [
        (f'[filter.sensors.{s.name}] kind', s.name, _COLUMNS[s.kind], f'{_COLUMNS[s.kind]} values for a {s.kind}')
        for s in inputs.sensors
    ]  # fmt: skip
    for key, name, n, what in wanted:
        _, v = inputs.values(name)
        # a quaternion may come with more (a covariance); rates and directions are exactly so
        if v.shape[1] < n or (n < 4 and v.shape[1] != n):
            raise MissionConfigError(
                inputs.mission.path, key, f'a stream of {what}',
                f'[streams.{name}] with {v.shape[1]} column{"s" * (v.shape[1] != 1)} ({", ".join(inputs.recorded[name].columns) or "none"})',
            )  # fmt: skip


def mount_vector_streams(inputs: ReplayInputs, tree: FrameTree) -> None:
    """The gyro's and the vector sensors' readings rotated into body axes (``sensor_frames``)."""
    names = [inputs.gyro, *(s.name for s in inputs.sensors if s.kind == 'vector')]
    for name in names:
        mounting = mounting_of(inputs.mission, inputs.recorded, tree, name, attitude=False)
        if mounting is not None:
            t, v = inputs.values(name)
            inputs._values[name] = (t, rotate_into_body(v, mounting))
            inputs.mountings[name] = mounting


def read_attitude_streams(inputs: ReplayInputs, tree: FrameTree | None = None) -> None:
    """Every attitude stream's values replaced by ``body_from_gcrf`` scalar-last quaternions.

    The reading of each (declared or detected from the gyro, ``attitude_streams``) is kept in
    ``inputs.conventions`` for the summary and the events; a stream of a sensor frame of
    ``tree`` is turned into the body's with its mounting.
    """
    tree = tree if tree is not None else FrameTree()
    quaternion_sensors = [s.name for s in inputs.sensors if s.kind == 'quaternion']
    gyro = inputs.values(inputs.gyro)
    witness = direction_witness(list(vector_readings(inputs)))
    compare = inputs.config.get('compare') or {}
    for key, name in compare.items():
        if key not in ('truth', 'onboard'):
            continue  # the mode stream is not an attitude (replay.analysis.mode_comparison)
        vectors = {s.name for s in inputs.sensors if s.kind != 'quaternion'}
        if name == inputs.gyro or name in vectors:
            raise MissionConfigError(
                inputs.mission.path, f'[compare] {key}', 'an attitude stream (quaternions)',
                f'{name!r}, the {"gyro" if name == inputs.gyro else "vector sensor"}',
            )  # fmt: skip
    for name in attitude_stream_names(inputs.mission, quaternion_sensors):
        if name not in inputs.recorded:
            continue
        t, v = inputs.values(name)
        mounting = mounting_of(inputs.mission, inputs.recorded, tree, name, attitude=True)
        if mounting is not None:
            inputs.mountings[name] = mounting
        q, convention = read_attitude_stream(
            inputs.mission, inputs.recorded, name, gyro, (t, v), witness,
            (mounting.frame, mounting.body_from_frame) if mounting else None,
        )  # fmt: skip
        inputs._values[name] = (t, q)
        inputs.conventions[name] = convention


def vector_readings(inputs: ReplayInputs, most: int = 400):
    """Up to ``most`` readings of each vector sensor with their GCRF references, for a witness."""
    for spec in inputs.sensors:
        if spec.kind != 'vector' or spec.target not in ('sun', 'nadir', 'magnetic_field'):
            continue
        t, v = inputs.values(spec.name)
        ok = np.flatnonzero(np.all(np.isfinite(v[:, :3]), axis=1))
        if ok.size < 10:
            continue
        rows = ok[np.linspace(0, ok.size - 1, min(most, ok.size)).astype(int)]
        field = bundled_wmm() if spec.target == 'magnetic_field' else None
        scene = Scene.from_orbit(inputs.orbit, t[rows], magnetic_model=field)
        body = v[rows, :3] / np.linalg.norm(v[rows, :3], axis=1, keepdims=True)
        ref = reference_direction(spec, scene)
        seen = np.all(np.isfinite(ref), axis=1)  # not in a gap of the orbit
        yield spec.name, t[rows][seen], body[seen], ref[seen]


def filter_inputs(inputs: ReplayInputs) -> FilterInputs:
    """The filter's grid, gyro rates and vector measurements (with references) on it."""
    t_g, w_g = inputs.values(inputs.gyro)
    readings = {s.name: inputs.values(s.name) for s in inputs.sensors}
    lo, hi = t_g[0], t_g[-1]
    grid = np.unique(
        np.concatenate([t_g, *[t[(t >= lo) & (t <= hi)] for t, _ in readings.values()]])
    )
    sample = (inputs.config.get('filter') or {}).get('gyro_sample', 'interval_start')
    gyro = rates_on_grid(t_g, w_g, grid, sample)
    n = grid.size
    rows = {
        name: np.searchsorted(grid, t[(t >= lo) & (t <= hi)]) for name, (t, _) in readings.items()
    }
    need_field = [s for s in inputs.sensors if s.target == 'magnetic_field']
    scene_all = Scene.from_orbit(
        inputs.orbit, grid, magnetic_model=bundled_wmm() if need_field else None
    )
    measurements = []
    for spec in inputs.sensors:
        t, v = readings[spec.name]
        inside = (t >= lo) & (t <= hi)
        v = v[inside]
        r = rows[spec.name]
        if spec.kind == 'quaternion':
            q = np.full((n, 4), np.nan)
            q[r] = v[:, :4]
            measurements.append(QuaternionMeasurements(spec.name, q, spec.quaternion_covariance()))
            continue
        ref = np.tile([1.0, 0.0, 0.0], (n, 1))
        ref[r] = reference_direction(spec, scene_all.take(r))
        # no orbit there (a gap of the orbit's samples): no reference, so no measurement
        blind = ~np.all(np.isfinite(ref[r]), axis=1)
        ref[r[blind]] = [1.0, 0.0, 0.0]
        v = np.where(blind[:, None], np.nan, v)
        if spec.kind == 'vector':
            body = np.full((n, 3), np.nan)
            body[r] = v[:, :3]
            measurements.append(
                VectorMeasurements(spec.name, ref, body, spec.sigma, spec.disturbance_threshold)
            )
        else:
            angles = np.full((n, 2), np.nan)
            angles[r] = v[:, :2]
            measurements.append(
                DihedralPairMeasurements(spec.name, spec.pair, ref, angles, spec.sigma)
            )
    return FilterInputs(grid, gyro, measurements)


def initial_attitude(fi: FilterInputs, inputs: ReplayInputs | None = None) -> NDArray[np.float64]:
    """``body_from_gcrf`` at the first epoch with a deterministic attitude.

    A quaternion reading, or the SVD Wahba solution of two or more directions
    (``reconstruct.attitude_filter.deterministic_attitude``).
    """
    first = first_deterministic_attitude(fi.measurements, len(fi.t_ns))
    if first is not None:
        return first[1]
    where = ''
    if inputs is not None:
        counts = ', '.join(
            f'{m.name} {int(np.count_nonzero(np.all(np.isfinite(_readings(m)), axis=1)))}'
            for m in fi.measurements
        )
        damage = inputs.recorded.warnings
        where = (
            f'{inputs.recorded.path.name}: '
            + (f'readings per sensor: {counts}; ' if counts else 'no attitude sensor read; ')
            + (f'{len(damage)} losses while reading, the first: {damage[0]}; ' if damage else '')
        )
    msg = (
        f'replay: {where}expected an epoch with a quaternion or two directions to start the '
        'filter from, found none'
    )
    raise ValueError(msg)


def _readings(m) -> NDArray[np.float64]:
    """A packed measurement's readings (N, k): a quaternion, a body vector or two angles."""
    for attr in ('body_from_ref', 'body', 'angles'):
        if hasattr(m, attr):
            return np.atleast_2d(getattr(m, attr))
    return np.zeros((0, 1))


def find_bias_steps(inputs: ReplayInputs) -> list[BiasStep]:
    """Gyro bias steps against the first quaternion sensor (none without one)."""
    quat = [s for s in inputs.sensors if s.kind == 'quaternion']
    if not quat:
        return []
    t_g, w_g = inputs.values(inputs.gyro)
    t_q, q = inputs.values(quat[0].name)
    t_r, r = rate_residuals(t_g, w_g, t_q, q[:, :4])
    return detect_bias_steps(
        t_r,
        r,
        window_s=inputs.events['bias_window_s'],
        threshold_rad_s=inputs.events['bias_step_rad_s'],
    )


def bias_step_kicks(
    inputs: ReplayInputs, t_ns: NDArray[np.int64]
) -> tuple[list[BiasStep], NDArray[np.float64]]:
    """The gyro bias steps and the bias variance (rad/s)² to add at each filter step.

    At a step the filter's bias covariance is re-opened by the step's size and three times
    its noise, so the filter follows it instead of rejecting what shows it.
    """
    steps = find_bias_steps(inputs)
    kick = np.zeros(t_ns.size)
    for st in steps:
        k = min(int(np.searchsorted(t_ns, st.t_ns)), t_ns.size - 1)
        kick[k] += float(np.sum(st.step_rad_s**2)) + 9 * st.noise_rad_s**2
    return steps, kick


def _compare(
    name: str,
    values: tuple[NDArray[np.int64], NDArray[np.float64]],
    res_t: NDArray[np.int64],
    q_s: NDArray[np.float64],
    cov: NDArray[np.float64],
) -> Comparison:
    """A recorded attitude series (epochs, quaternions) against the smoothed attitude."""
    t, v = values
    inside = (t >= res_t[0]) & (t <= res_t[-1])
    t, q = t[inside], v[inside, :4]
    est, _ = interpolate_attitude(res_t, q_s, t, method='LINEAR')
    k = np.clip(np.searchsorted(res_t, t), 0, len(res_t) - 1)
    return Comparison(name, t, attitude_error(q, est), cov[k])


def compare_with_plan(inputs: ReplayInputs) -> PlanComparison:
    """The relative navigation against the mission's guidance plan (impulses estimated)."""
    cfg = inputs.plan
    t, v = inputs.values(cfg.navigation)
    if v.shape[1] < 6:
        raise MissionConfigError(
            inputs.mission.path, f'[streams.{cfg.navigation}] field',
            'position and velocity (6 columns)', f'{v.shape[1]} columns',
        )  # fmt: skip
    inside = (t >= cfg.plan.epoch_utc_ns + round(cfg.plan.t1_s * 1e9)) & np.all(
        np.isfinite(v[:, :3]), axis=1
    )
    return compare_plan_to_flight(
        cfg.plan, t[inside], v[inside, :3], v[inside, 3:6],
        sigma_position_m=cfg.sigma_position_m, sigma_velocity_m_s=cfg.sigma_velocity_m_s,
        misexecution_fraction=cfg.misexecution_fraction,
        misexecution_angle_rad=np.radians(cfg.misexecution_angle_deg),
    )  # fmt: skip


REPLAY_STEPS = 6  # the steps run_replay announces to ``progress``


def _filter_and_smooth(inputs: ReplayInputs, fi: FilterInputs, q0, kick, step):
    """The filter and the smoother; with misalignments estimated, once more without them.

    Returns:
        (filter inputs as filtered, record, smoothed pass with the misalignment budget,
        misalignments, whether they were taken out).
    """
    rec = run_mekf(fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings, bias_kick=kick)
    step('smoother')
    sm = rts_smooth(rec)
    misalignments = sensor_misalignments(fi, sm, rec)
    applied = bool(inputs.settings.estimate_misalignment and misalignments)
    if applied:
        # the same pass again with each sensor's misalignment taken out of its readings
        fi = corrected(fi, misalignments)
        rec = run_mekf(
            fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings, bias_kick=kick
        )
        sm = rts_smooth(rec)
    return fi, rec, _with_budget(fi, sm, rec, misalignments, applied), misalignments, applied


def _with_budget(fi: FilterInputs, sm, rec, misalignments, applied: bool):
    """The smoothed pass with the misalignment budget in its covariance (where it matters)."""
    budget = misalignment_covariance(fi, sm, rec, misalignments, applied=applied)
    if budget is None:
        return sm
    # where only the vector sensors hold the attitude, their misalignment is in its error
    p = sm.p.copy()
    p[:, :3, :3] += budget
    return replace(sm, p=p)


def run_replay(inputs: ReplayInputs, progress: Callable[[str], None] | None = None) -> ReplayResult:
    """Filter, smooth, predict, compare and find events (see the module docstring).

    ``progress`` is called with the name of each step as it begins.
    """
    from replay.analysis.pass_events import find_events

    step = progress or (lambda _msg: None)
    step('filter inputs')
    fi = filter_inputs(inputs)
    q0 = initial_attitude(fi, inputs)
    step('bias steps')
    steps, kick = bias_step_kicks(inputs, fi.t_ns)
    step('filter')
    fi, rec, sm, misalignments, applied = _filter_and_smooth(inputs, fi, q0, kick, step)
    setpoints = None
    if 'reconstruct' in inputs.config:
        from replay.analysis.setpoint_solutions import fed_filter_inputs, solve_setpoints

        step('three-setpoint solutions')
        setpoints = solve_setpoints(inputs, fi.t_ns, sm)
        if inputs.config['reconstruct'].get('feed_filter', False):
            # the solutions in the filter in place of the controls' raw readings, once more
            step('filter with the three-setpoint solutions')
            fi = fed_filter_inputs(inputs, fi, setpoints)
            rec = run_mekf(
                fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings, bias_kick=kick
            )
            sm = _with_budget(fi, rts_smooth(rec), rec, misalignments, applied)
    step('prediction and comparisons')
    pred = prediction_provider(inputs.mission, inputs.orbit)
    pred_q = None
    if pred is not None:
        pred_q = pred[1].attitude(fi.t_ns).body_from_gcrf_xyzw
    res = ReplayResult(inputs, fi, rec, sm, pred[0] if pred else None, pred_q, steps)
    res.misalignments = misalignments
    res.misalignment_applied = applied
    res.predictor = pred[1] if pred else None
    cov = sm.p[:, :3, :3]
    if pred_q is not None:
        known = np.all(np.isfinite(pred_q), axis=1)  # none in a gap of the orbit's samples
        res.comparisons['prediction'] = Comparison(
            'prediction', fi.t_ns[known], attitude_error(pred_q[known], sm.q[known]), cov[known]
        )
    for key in ('truth', 'onboard'):
        name = (inputs.config.get('compare') or {}).get(key)
        if name and name in inputs.recorded:
            res.comparisons[key] = _compare(name, inputs.values(name), fi.t_ns, sm.q, cov)
    if setpoints is not None:
        res.setpoints = setpoints
        res.comparisons['three_setpoint'] = setpoints.comparison
    if inputs.plan is not None:
        step('plan comparison')
        res.plan = compare_with_plan(inputs)
    from replay.analysis.timeline_comparison import leg_comparison

    res.legs = leg_comparison(res)
    res.modes = compare_modes(res)
    step('events')
    res.events, res.expected_outages = find_events(res)
    return res


__all__ = [
    'REPLAY_STEPS',
    'FilterInputs',
    'ReplayInputs',
    'ReplayResult',
    'bias_step_kicks',
    'compare_with_plan',
    'filter_inputs',
    'find_bias_steps',
    'initial_attitude',
    'load_replay_inputs',
    'run_replay',
    'sorted_values',
]
