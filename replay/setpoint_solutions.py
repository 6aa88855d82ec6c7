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

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.pass_resolution import AttitudeSeries
from replay.predicted_attitude import interpolate_attitude
from sensors.gyros import RateGyro

if TYPE_CHECKING:
    from reconstruct.attitude_smoother import SmoothedPass
    from replay.attitude_comparison import Comparison
    from replay.pass_replay import ReplayInputs


@dataclass(frozen=True)
class SetpointSolutions:
    """The deterministic resolution of the pass and how it compares with the smoother.

    Attributes:
        series: Attitude, status, candidate count and residuals at each epoch.
        comparison: Solution against the smoothed attitude at the solved epochs.
        bias_removed: Control rate gyros whose bias was removed.
    """

    series: AttitudeSeries
    comparison: Comparison
    bias_removed: tuple[str, ...] = ()


def solve_setpoints(
    inputs: ReplayInputs, t_ns: NDArray[np.int64], smoothed: SmoothedPass
) -> SetpointSolutions | None:
    """The three-setpoint solutions, when the mission file has a ``[reconstruct]`` table."""
    from replay.attitude_comparison import Comparison, attitude_error
    from replay.reconstruct_command import control_sensors, resolve_mission_pass

    table = inputs.config.get('reconstruct')
    if table is None:
        return None
    names, sensors = control_sensors(inputs.mission)
    first = inputs.recorded[names[0]].t_ns
    q_s, _ = interpolate_attitude(t_ns, smoothed.q, first, method='LINEAR')
    k = np.clip(np.searchsorted(t_ns, first), 0, t_ns.size - 1)
    correction, removed = {}, []
    if table.get('remove_filter_bias', True):
        for name in names:
            if isinstance(sensors[name], RateGyro):
                correction[name] = smoothed.bias[k] @ sensors[name].axis_body()
                removed.append(name)
    start = np.flatnonzero(np.all(np.isfinite(q_s), axis=1))
    initial = Rotation.from_quat(q_s[start[0]]) if start.size else None
    series = resolve_mission_pass(
        inputs.mission, inputs.recorded, inputs.orbit, names, sensors,
        initial=initial, correction=correction,
    )  # fmt: skip
    ok = series.solved & np.all(np.isfinite(q_s), axis=1)
    error = attitude_error(series.body_from_gcrf_xyzw[ok], q_s[ok])
    comparison = Comparison('three_setpoint', first[ok], error, smoothed.p[k[ok], :3, :3])
    return SetpointSolutions(series, comparison, tuple(removed))


__all__ = ['SetpointSolutions', 'solve_setpoints']
