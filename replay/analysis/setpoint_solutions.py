"""The MARMOTTES three-setpoint solutions of a replayed pass, beside the filter's attitude.

With a ``[reconstruct]`` table (three control sensors of the mission's ``[sensors.*]``
catalogue, each reading its stream), the replay resolves every epoch of the first control
sensor deterministically (``reconstruct.pass_resolution``), starting from the smoothed attitude
at the first epoch. A rate gyro among the controls has the smoother's bias removed first
(``remove_filter_bias = true``, the default): MARMOTTES integrates its rate, and an
uncorrected bias of 5e-5 rad/s turns into a yaw drift of 15° over a 90-minute pass.

The solutions are compared with the smoothed attitude (an independent reconstruction from the
same pass), and their statuses feed two events: ``solution_ambiguity`` (several attitudes meet
the three setpoints for a run of epochs) and ``branch_change`` (the resolution follows
another branch than the filter's: its attitude departs from the smoothed one by more than
``branch_change_deg``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ingest.errors import MissionConfigError
from reconstruct.pass_resolution import AttitudeSeries
from replay.prediction.attitude_provider import interpolate_attitude
from sensors.gyros import RateGyro

if TYPE_CHECKING:
    from reconstruct.attitude_smoother import SmoothedPass
    from replay.analysis.attitude_comparison import Comparison
    from replay.analysis.replay_types import FilterInputs, ReplayInputs


@dataclass(frozen=True)
class SetpointSolutions:
    """The deterministic resolution of the pass and how it compares with the smoother.

    Attributes:
        series: Attitude, status, candidate count and residuals at each epoch.
        comparison: Solution against the smoothed attitude at the solved epochs, with the sum
            of both covariances.
        bias_removed: Control rate gyros whose bias was removed.
        covariance: Each solution's error covariance from the controls' precisions,
            rad² (N, 3, 3) (``reconstruct.solution_covariance``; NaN where undefined).
    """

    series: AttitudeSeries
    comparison: Comparison
    bias_removed: tuple[str, ...] = ()
    covariance: NDArray[np.float64] | None = None


def solve_setpoints(
    inputs: ReplayInputs, t_ns: NDArray[np.int64], smoothed: SmoothedPass
) -> SetpointSolutions | None:
    """The three-setpoint solutions, when the mission file has a ``[reconstruct]`` table."""
    from reconstruct.solution_covariance import solution_covariance
    from replay.analysis.attitude_comparison import Comparison, attitude_error
    from replay.analysis.reconstruct_command import (
        control_sensors,
        mission_scene,
        resolve_mission_pass,
    )

    table = inputs.config.get('reconstruct')
    if table is None:
        return None
    names, sensors = control_sensors(inputs.mission)
    if names[0] not in inputs.recorded:
        return None  # the first control gives the epochs: silent, it leaves none to solve
    first = inputs.recorded[names[0]].t_ns
    q_s, _ = interpolate_attitude(t_ns, smoothed.q, first, method='LINEAR')
    k = np.clip(np.searchsorted(t_ns, first), 0, t_ns.size - 1)
    correction, removed = {}, []
    if table.get('remove_filter_bias', True):
        for name in names:
            if isinstance(sensors[name], RateGyro):
                correction[name] = smoothed.bias[k] @ sensors[name].axis_body()
                removed.append(name)
    series = resolve_mission_pass(
        inputs.mission, inputs.recorded, inputs.orbit, names, sensors,
        **_initial_state(t_ns, smoothed, first, q_s), correction=correction,
    )  # fmt: skip
    cov = solution_covariance(
        [sensors[n] for n in names], mission_scene(inputs.mission, inputs.orbit, first),
        series.body_from_gcrf_xyzw,
        initial_covariance=smoothed.p[k[0], :3, :3] if k.size else None,
        bias_variance=_residual_bias_variance(names, sensors, correction, smoothed, k),
    )  # fmt: skip
    ok = series.solved & np.all(np.isfinite(q_s), axis=1) & np.all(np.isfinite(cov), axis=(1, 2))
    error = attitude_error(series.body_from_gcrf_xyzw[ok], q_s[ok])
    # two independent estimates: their difference has the sum of their covariances
    comparison = Comparison('three_setpoint', first[ok], error, smoothed.p[k[ok], :3, :3] + cov[ok])
    return SetpointSolutions(series, comparison, tuple(removed), cov)


def fed_filter_inputs(
    inputs: ReplayInputs, fi: FilterInputs, sol: SetpointSolutions
) -> FilterInputs:
    """The filter's inputs with the solutions in place of the control sensors' raw readings.

    A filter sensor reading a control's topic loses its readings where a solution stands (they
    are in it: counted twice, the filter would trust them twice), and keeps the others; the
    solved epochs join as a quaternion measurement with their covariance
    (``as_filter_measurements``).

    ``check_feed_filter`` has refused a control reading the filter's gyro.
    """
    from reconstruct.solution_covariance import as_filter_measurements
    from replay.analysis.reconstruct_command import control_sensors

    mission = inputs.mission
    names, _ = control_sensors(mission)
    topics = set().union(*(_topics(mission, n) for n in names))
    fed = as_filter_measurements(sol.series, sol.covariance, fi.t_ns)
    solved = np.all(np.isfinite(fed.body_from_ref), axis=1)
    kept = [
        _without_readings(m, solved) if _topics(mission, m.name) & topics else m
        for m in fi.measurements
    ]
    return dataclasses.replace(fi, measurements=[*kept, fed])


def check_feed_filter(inputs: ReplayInputs) -> None:
    """Before any work: with ``feed_filter``, no control rate gyro may read the filter's gyro.

    Raises:
        MissionConfigError: Naming ``[reconstruct] feed_filter`` and the gyro: the solutions'
            integrated rate would be the filter's own, counted twice.
    """
    table = inputs.config.get('reconstruct') or {}
    if not table.get('feed_filter', False):
        return
    from replay.analysis.reconstruct_command import control_sensors  # with pyarrow: only here

    mission = inputs.mission
    names, sensors = control_sensors(mission)
    gyro_topics = _topics(mission, inputs.gyro)
    rates = [
        n for n in names if isinstance(sensors[n], RateGyro) and _topics(mission, n) & gyro_topics
    ]
    if rates:
        raise MissionConfigError(
            mission.path, '[reconstruct] feed_filter',
            'controls whose readings the filter does not already integrate',
            f'{", ".join(rates)} reading the filter\'s gyro',
        )  # fmt: skip


def _topics(mission: Any, stream: str) -> set[str]:
    spec = mission.streams.get(stream)
    if spec is None:
        return set()
    return set(spec.topics or (spec.topic,))


def _without_readings(m: Any, rows: NDArray[np.bool_]) -> Any:
    """A filter sensor without its readings at ``rows`` (grid steps), the others kept."""
    for data in ('body', 'body_from_ref', 'angles'):
        if hasattr(m, data):
            values = np.array(getattr(m, data), dtype=np.float64, copy=True)
            values[rows] = np.nan
            return dataclasses.replace(m, **{data: values})
    msg = f'{m.name}: expected a measurement of a known kind, found {type(m).__name__}'
    raise TypeError(msg)


def _initial_state(
    t_ns: NDArray[np.int64], smoothed: SmoothedPass, first: NDArray[np.int64], q_s: NDArray
) -> dict[str, Any]:
    """The smoothed attitude one control step before the first epoch, its epoch and its rate.

    A kinematic setpoint needs the step into the first epoch; where the smoothed attitude
    does not reach that far back, the first epoch's own, 1 ns before it (as before).
    """
    start = np.flatnonzero(np.all(np.isfinite(q_s), axis=1))
    if not start.size:
        return {'initial': None}
    step = int(np.median(np.diff(first))) if first.size > 1 else 0
    t0 = int(first[start[0]])
    if step > 0 and t0 - 2 * step >= int(t_ns[0]):
        q2, _ = interpolate_attitude(
            t_ns, smoothed.q, np.array([t0 - 2 * step, t0 - step]), method='LINEAR'
        )
        if np.all(np.isfinite(q2)):
            r = Rotation.from_quat(q2)
            omega = -(r[1] * r[0].inv()).as_rotvec() / (step * 1e-9)
            return {'initial': r[1], 'initial_t_ns': t0 - step, 'initial_omega_body': omega}
    return {'initial': Rotation.from_quat(q_s[start[0]])}


def _residual_bias_variance(names, sensors, correction, smoothed, k) -> NDArray[np.float64]:
    """Per control: the variance of a rate gyro's bias left in its readings, (rad/s)².

    The smoother's bias variance along the gyro's axis when its estimate was removed; without
    the removal, the bias itself is the error: the smoother's estimate squared plus its
    variance. Zero for geometric sensors.
    """
    out = np.zeros(len(names))
    if not k.size:
        return out
    cov_b = smoothed.p[k[0], 3:6, 3:6]
    for j, name in enumerate(names):
        if isinstance(sensors[name], RateGyro):
            a = sensors[name].axis_body()
            out[j] = a @ cov_b @ a
            if name not in correction:
                out[j] += float(smoothed.bias[k[0]] @ a) ** 2
    return out


__all__ = ['SetpointSolutions', 'check_feed_filter', 'fed_filter_inputs', 'solve_setpoints']
