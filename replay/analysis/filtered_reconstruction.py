"""``marmotte reconstruct --filter ekf|ukf [--smooth]``: the attitude of a pass by filtering.

The mission file's ``[filter]`` and ``[filter.sensors.*]`` tables (as ``marmotte replay``
reads them) give the gyro and the sensors. ``ekf`` is the multiplicative EKF with gating and
the replay's gyro-bias-step handling; ``ukf`` the unscented variant on filterpy (USQUE error
state; about 400 steps/s, a Python loop); ``--smooth`` adds the RTS smoother to the EKF (the
UKF has no smoother here). Outputs in the directory, each written atomically:
``attitude.csv`` and ``attitude.parquet`` (epoch, ``body_from_gcrf`` x y z w, gyro bias, 3σ of
the attitude about each body axis and of the bias) and ``attitude.mcap`` (indexed, zstd:
``/attitude`` as geometry_msgs/QuaternionStamped, ``/attitude/estimate`` as
``marmotte_msgs/msg/AttitudeEstimate`` with the bias and both 3σ).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray
from rosbags.typesys import get_types_from_msg

from ingest.atomic import atomic_output, refuse_overwrite_input
from ingest.fixed_encoding import encode_stamped, member_columns
from ingest.mcap_writer import open_mcap_writer
from reconstruct.attitude_filter import ErrorCovariance
from replay.shared.custom_messages import typestore_with_custom_types

METHODS = ('ekf', 'ukf')
ESTIMATE = 'marmotte_msgs/msg/AttitudeEstimate'
ESTIMATE_MSG = """std_msgs/Header header
geometry_msgs/Quaternion body_from_gcrf
geometry_msgs/Vector3 gyro_bias        # rad/s, body axes
geometry_msgs/Vector3 attitude_3sigma  # rad, about each body axis
geometry_msgs/Vector3 bias_3sigma      # rad/s
"""


@dataclass(frozen=True)
class AttitudeEstimate(ErrorCovariance):
    """A filtered (or smoothed) attitude over a pass (arrays over N steps).

    Attributes:
        t_ns: Epochs, UTC int64 ns.
        q: ``body_from_gcrf`` (x, y, z, w), (N, 4).
        bias: Gyro bias, rad/s (N, 3).
        p: Error covariance [δθ, δb, …], (N, nx, nx).
        method: ``ekf`` or ``ukf``.
        smoothed: Whether the RTS smoother ran.
        calibration: Gyro scale factors then misalignments when the mission's ``[filter]``
            estimates them (``reconstruct.gyro_calibration``), else (N, 0).
    """

    t_ns: NDArray[np.int64]
    q: NDArray[np.float64]
    bias: NDArray[np.float64]
    p: NDArray[np.float64]
    method: str
    smoothed: bool
    calibration: NDArray[np.float64] | None = None


def filter_pass(
    log: Path, mission: Path, *, method: str = 'ekf', smooth: bool = False
) -> AttitudeEstimate:
    """Filter (and smooth) the pass with the mission's ``[filter]`` sensors.

    Raises:
        ValueError: For an unknown method, or ``smooth`` with the UKF.
    """
    from reconstruct.attitude_filter import run_mekf
    from reconstruct.attitude_smoother import rts_smooth
    from reconstruct.attitude_ukf import run_ukf
    from replay.analysis.pass_replay import (
        bias_step_kicks,
        filter_inputs,
        initial_attitude,
        load_replay_inputs,
    )

    if method not in METHODS:
        msg = f'reconstruct: expected --filter among {", ".join(METHODS)}, found {method!r}'
        raise ValueError(msg)
    if smooth and method != 'ekf':
        msg = 'reconstruct: --smooth runs the RTS smoother on the EKF (--filter ekf); the UKF has no smoother'
        raise ValueError(msg)
    inputs = load_replay_inputs(log, mission)
    fi = filter_inputs(inputs)
    q0 = initial_attitude(fi, inputs)
    if method == 'ukf':
        q, b, p = run_ukf(fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings)
        return AttitudeEstimate(fi.t_ns, q, b, p, method, False)
    _, kick = bias_step_kicks(inputs, fi.t_ns)
    rec = run_mekf(fi.t_ns, fi.gyro, fi.measurements, q0, settings=inputs.settings, bias_kick=kick)
    if smooth:
        sm = rts_smooth(rec)
        return AttitudeEstimate(fi.t_ns, sm.q, sm.bias, sm.p, method, True, sm.calibration)
    return AttitudeEstimate(fi.t_ns, rec.q, rec.bias, rec.p, method, False, rec.calibration)


def _columns(est: AttitudeEstimate) -> dict[str, NDArray]:
    cols: dict[str, NDArray] = {'t_ns': est.t_ns}
    for i, axis in enumerate('xyzw'):
        cols[f'q_{axis}'] = est.q[:, i]
    s3, b3 = 3 * est.attitude_sigma, 3 * est.bias_sigma
    for i, axis in enumerate('xyz'):
        cols[f'bias_{axis}_rad_s'] = est.bias[:, i]
    for i, axis in enumerate('xyz'):
        cols[f'attitude_3sigma_{axis}_rad'] = s3[:, i]
    for i, axis in enumerate('xyz'):
        cols[f'bias_3sigma_{axis}_rad_s'] = b3[:, i]
    if est.calibration is not None and est.calibration.size:
        from reconstruct.gyro_calibration import MISALIGNMENT_PAIRS, GyroParameters

        layout = GyroParameters.from_size(3 + est.calibration.shape[1])
        names = [f'scale_factor_{a}' for a in 'xyz'][: layout.n_scale]
        if layout.misalignment:
            names += ['misalignment_' + 'xyz'[i] + 'xyz'[j] + '_rad' for i, j in MISALIGNMENT_PAIRS]
        c3 = 3 * est.calibration_sigma
        for i, name in enumerate(names):
            cols[name] = est.calibration[:, i]
            cols[
                name.replace('_rad', '') + '_3sigma' + ('_rad' if name.endswith('_rad') else '')
            ] = c3[:, i]
    return cols


def write_estimate(est: AttitudeEstimate, out_dir: Path) -> list[Path]:
    """``attitude.csv``, ``attitude.parquet`` and ``attitude.mcap`` in ``out_dir``, atomically."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = _columns(est)
    csv_path = out_dir / 'attitude.csv'
    values = np.column_stack([c.astype(np.float64) for c in list(cols.values())[1:]])
    with atomic_output(csv_path, 'w') as f:
        f.write(','.join(cols) + '\n')
        # the epoch as an exact integer, the rest with every digit a float64 holds
        np.savetxt(f, np.column_stack([est.t_ns.astype(object), values.astype(object)]),
                   fmt=['%d'] + ['%.17g'] * values.shape[1], delimiter=',')  # fmt: skip
    parquet_path = out_dir / 'attitude.parquet'
    with atomic_output(parquet_path) as f:
        pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}), f)
    mcap_path = out_dir / 'attitude.mcap'
    store = typestore_with_custom_types()
    store.register(get_types_from_msg(ESTIMATE_MSG, ESTIMATE))
    s3, b3 = 3 * est.attitude_sigma, 3 * est.bias_sigma
    with open_mcap_writer(mcap_path) as writer:
        for topic, msgtype, columns, frame in (
            ('/attitude', 'geometry_msgs/msg/QuaternionStamped', member_columns('quaternion', est.q, 'xyzw'), 'gcrf'),
            ('/attitude/estimate', ESTIMATE, {
                **member_columns('body_from_gcrf', est.q, 'xyzw'),
                **member_columns('gyro_bias', est.bias),
                **member_columns('attitude_3sigma', s3),
                **member_columns('bias_3sigma', b3),
            }, 'body'),
        ):  # fmt: skip
            cid = writer.add_channel(
                topic, msgtype, store.generate_msgdef(msgtype, ros_version=2)[0]
            )
            writer.add_messages(
                cid, est.t_ns, encode_stamped(store.fielddefs, msgtype, est.t_ns, columns, frame)
            )
    return [csv_path, parquet_path, mcap_path]


def run_filtered(
    log: Path, mission: Path, out_dir: Path, *, method: str, smooth: bool
) -> tuple[AttitudeEstimate, list[Path]]:
    """The command: refuse to overwrite the inputs, filter, write."""
    refuse_overwrite_input(out_dir, [log, mission])
    est = filter_pass(log, mission, method=method, smooth=smooth)
    return est, write_estimate(est, out_dir)


__all__ = ['METHODS', 'AttitudeEstimate', 'filter_pass', 'run_filtered', 'write_estimate']
