"""``marmotte reconstruct``: a recorded pass and a mission file → an attitude series on disk.

The mission file (TOML) holds the ingest streams (``[streams.NAME]``), the sensor catalogue
(``[sensors.NAME]``, docs/sensor-definitions.md), the orbit (``[orbit]``) and::

    [reconstruct]
    control = ["sun_yaw", "sun_pitch", "earth_roll"]   # three sensors; a stream of each name
    initial_attitude_xyzw = [0, 0, 0, 1]               # optional: body_from_gcrf before the pass

Each control sensor reads the single field of the stream of the same name (in SI after the
stream's unit conversion). Outputs in the directory ``-o``: ``attitude.csv``,
``attitude.parquet`` and ``attitude.mcap`` (indexed, zstd; ``/attitude`` as
geometry_msgs/QuaternionStamped and ``/attitude/solution`` with status, candidate count,
rotation vector and residuals), each written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from ingest.atomic import atomic_output, refuse_overwrite_input
from ingest.errors import MissionConfigError
from ingest.fixed_encoding import encode_stamped, member_columns
from ingest.mcap_writer import open_mcap_writer
from ingest.mission import Mission, load_mission, read_mission_pass
from ingest.stream import Pass
from reconstruct.pass_resolution import AttitudeSeries, interpolate_values, resolve_pass
from reconstruct.status import SolutionStatus
from replay.analysis.mission_orbit import mission_orbit
from replay.analysis.mission_schema import check_mission
from sensors.catalogue import load_sensors
from sensors.magnetic_field import MagneticModel
from sensors.orbit import OrbitSource
from sensors.scene import Scene
from sensors.sensor import Sensor

SOLUTION_MSG = """std_msgs/Header header
geometry_msgs/Quaternion body_from_gcrf
geometry_msgs/Vector3 omega_body
uint8 status
uint32 candidates
float64[3] residuals
float64[3] singular_values
"""


def reconstruct_pass(log: Path, mission_path: Path) -> AttitudeSeries:
    """Read the pass, build the scene and resolve the control sensors at every epoch.

    Raises:
        MissionConfigError: When the ``[reconstruct]`` table or its sensors and streams do not fit.
    """
    mission = load_mission(mission_path)  # names the file and line on a TOML error
    check_mission(mission)
    names, sensors = control_sensors(mission)
    passed = read_mission_pass(log, mission)
    orbit = mission_orbit(mission, passed, passed[names[0]].t_ns)
    table = mission.raw['reconstruct']
    initial = None
    if 'initial_attitude_xyzw' in table:
        initial = Rotation.from_quat(np.asarray(table['initial_attitude_xyzw'], dtype=np.float64))
    rates = [n for n in names if sensors[n].kind.value == 'kinematic']
    if initial is None and rates:
        # a rate integrates from an attitude: without one, not one epoch could be solved
        raise MissionConfigError(
            mission.path, '[reconstruct] initial_attitude_xyzw',
            f'the attitude (body_from_gcrf, x y z w) the rate of {", ".join(rates)} starts from',
            'none (or run marmotte replay, which starts from the smoothed attitude)',
        )  # fmt: skip
    return resolve_mission_pass(mission, passed, orbit, names, sensors, initial=initial)


def control_sensors(mission: Mission) -> tuple[list[str], dict[str, Sensor]]:
    """The ``[reconstruct] control`` names and the mission's sensor catalogue, checked.

    Raises:
        MissionConfigError: When the table, a sensor or its stream is missing.
    """
    path = mission.path
    table = mission.raw.get('reconstruct')
    if (
        not isinstance(table, dict)
        or not isinstance(table.get('control'), list)
        or len(table['control']) != 3
    ):
        raise MissionConfigError(
            path,
            '[reconstruct] control',
            'three sensor names',
            repr(table and table.get('control')),
        )
    names = [str(x) for x in table['control']]
    sensors = load_sensors(path)
    for name in names:
        if name not in sensors:
            raise MissionConfigError(
                path, '[reconstruct] control',
                f'sensors defined in [sensors.*] (have {sorted(sensors)})', repr(name),
            )  # fmt: skip
        if name not in mission.streams:
            raise MissionConfigError(
                path, f'[streams.{name}]', "a stream giving the sensor's readings", 'none'
            )
    return names, sensors


def resolve_mission_pass(
    mission: Mission,
    passed: Pass,
    orbit: OrbitSource,
    names: list[str],
    sensors: dict[str, Sensor],
    *,
    initial: Rotation | None = None,
    initial_omega_body: NDArray[np.float64] | None = None,
    initial_t_ns: int | None = None,
    correction: dict[str, NDArray[np.float64]] | None = None,
) -> AttitudeSeries:
    """Resolve the control sensors' readings at the first one's epochs.

    Args:
        mission: The mission file.
        passed: Its streams, read from the log.
        orbit: The spacecraft's orbit.
        names: The three control sensors (each reads the single field of its stream).
        sensors: The catalogue.
        initial: Attitude before the first epoch.
        initial_omega_body: Its mean rotation vector, rad/s, satellite frame (default zero).
        initial_t_ns: Its epoch, UTC int64 ns (default 1 ns before the first epoch).
        correction: Per control sensor, values to subtract at the first sensor's epochs (a
            rate gyro's bias as a filter estimated it).
    """
    path = mission.path
    first = passed[names[0]]
    t_ns = first.t_ns
    values = np.empty((t_ns.size, 3))
    for j, name in enumerate(names):
        if name not in passed:  # a control that read nothing this pass: no solution anywhere
            values[:, j] = np.nan
            continue
        stream = passed[name]
        if len(stream.columns) != 1:
            raise MissionConfigError(
                path, f'[streams.{name}] field', 'exactly one field (the sensor reading)',
                repr(list(stream.columns)),
            )  # fmt: skip
        col = np.asarray(next(iter(stream.columns.values())), dtype=np.float64)
        values[:, j] = (
            col
            if j == 0
            else interpolate_values(
                t_ns, stream.t_ns, col, angle=sensors[name].kind.value == 'geometric'
            )
        )
        if correction and name in correction:
            values[:, j] -= correction[name]
    scene = mission_scene(mission, orbit, t_ns)
    return resolve_pass(
        [sensors[n] for n in names], values, scene, initial=initial,
        initial_omega_body=initial_omega_body, initial_t_ns=initial_t_ns,
    )  # fmt: skip


def mission_scene(mission: Mission, orbit: OrbitSource, t_ns: NDArray[np.int64]) -> Scene:
    """The scene at ``t_ns``, with the mission's ``[environment] magnetic_model`` if it has one."""
    magnetic = None
    if 'magnetic_model' in mission.raw.get('environment', {}):
        magnetic = MagneticModel.from_cof(
            mission.path.parent / mission.raw['environment']['magnetic_model']
        )
    return Scene.from_orbit(orbit, t_ns, magnetic_model=magnetic)


def _columns(series: AttitudeSeries) -> dict[str, np.ndarray]:
    q = series.body_from_gcrf_xyzw
    cols: dict[str, np.ndarray] = {'t_ns': series.t_ns}
    for i, axis in enumerate('xyzw'):
        cols[f'q_{axis}'] = q[:, i]
    for i, axis in enumerate('xyz'):
        cols[f'omega_body_{axis}'] = series.omega_body[:, i]
    cols['status'] = series.status.astype(np.int64)
    cols['status_name'] = np.array([SolutionStatus(s).name for s in series.status])
    cols['candidates'] = series.candidates
    for i, name in enumerate(series.sensors):
        cols[f'residual_{name}'] = series.residuals[:, i]
    sv = series.singular if series.singular is not None else np.full((len(series), 3), np.nan)
    for i in range(3):
        cols[f'sigma_{i + 1}'] = sv[:, i]
    cols['condition'] = series.condition
    return cols


def write_attitude_series(series: AttitudeSeries, out_dir: Path) -> list[Path]:
    """Write CSV, Parquet and MCAP files of the series (atomically) and return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = _columns(series)
    csv_path = out_dir / 'attitude.csv'
    with atomic_output(csv_path, 'w') as f:
        f.write(','.join(cols) + '\n')
        arrays = list(cols.values())
        for i in range(len(series)):
            f.write(','.join(str(a[i]) for a in arrays) + '\n')
    parquet_path = out_dir / 'attitude.parquet'
    with atomic_output(parquet_path) as f:
        pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}), f)
    mcap_path = out_dir / 'attitude.mcap'
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(SOLUTION_MSG, 'marmotte_msgs/msg/AttitudeSolution'))
    ok = series.solved
    t = series.t_ns[ok]
    q = series.body_from_gcrf_xyzw[ok]
    with open_mcap_writer(mcap_path) as writer:
        for topic, msgtype, times, cols, frame in (
            ('/attitude', 'geometry_msgs/msg/QuaternionStamped', t,
             member_columns('quaternion', q, 'xyzw'), 'gcrf'),
            ('/attitude/solution', 'marmotte_msgs/msg/AttitudeSolution', series.t_ns, {
                **member_columns('body_from_gcrf', np.nan_to_num(series.body_from_gcrf_xyzw, nan=0.0), 'xyzw'),
                **member_columns('omega_body', np.nan_to_num(series.omega_body)),
                'status': series.status,
                'candidates': series.candidates,
                'residuals': np.nan_to_num(series.residuals),
                'singular_values': np.nan_to_num(
                    series.singular if series.singular is not None else np.zeros((len(series), 3))
                ),
            }, 'body'),
        ):  # fmt: skip
            cid = writer.add_channel(
                topic, msgtype, store.generate_msgdef(msgtype, ros_version=2)[0]
            )
            writer.add_messages(
                cid, times, encode_stamped(store.fielddefs, msgtype, times, cols, frame)
            )
    return [csv_path, parquet_path, mcap_path]


def run(log: Path, mission: Path, out_dir: Path) -> tuple[AttitudeSeries, list[Path]]:
    """The command: refuse to overwrite the inputs, resolve, write."""
    refuse_overwrite_input(out_dir, [log, mission])
    series = reconstruct_pass(log, mission)
    return series, write_attitude_series(series, out_dir)


__all__ = [
    'control_sensors',
    'reconstruct_pass',
    'resolve_mission_pass',
    'run',
    'write_attitude_series',
]
