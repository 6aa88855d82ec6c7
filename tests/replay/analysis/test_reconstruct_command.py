"""``marmotte reconstruct`` end to end: a simulated pass written as MCAP, a mission file, outputs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from ingest.fixed_encoding import encode_fixed
from ingest.fixed_layout import Serialization, plan_layout
from ingest.mcap_writer import open_mcap_writer
from ingest.read import read_pass
from tests.reconstruct.test_pass_resolution import _pass, _sensors

MISSION = """
[mission]
name = "dawn-dusk"
time_basis = "header"

[orbit.elements]
epoch = "2026-06-21T06:00:00Z"
a_km = 7078.0
e = 0.001
i_deg = 98.2
raan_deg = {raan_deg}
argp_deg = 0.0
mean_anomaly_deg = 0.0

[sensors.sun_yaw]
type = "dihedral"
precision_deg = 1e-7
sensitive = [0, 0, 1]
zero_reference = [0, 1, 0]
target = "sun"

[sensors.sun_pitch]
type = "dihedral"
precision_deg = 1e-7
sensitive = [1, 0, 0]
zero_reference = [0, 1, 0]
target = "sun"

[sensors.earth_roll]
type = "earth"
precision_deg = 1e-7
sensitive = [1, 0, 0]
zero_reference = [0, 0, 1]
field_of_view = {{ cone = {{ axis = [0, 0, 1], half_angle_deg = 30 }} }}

[streams.sun_yaw]
topic = "/sun_sensor/yaw"
field = "vector.x"
unit = "deg"

[streams.sun_pitch]
topic = "/sun_sensor/pitch"
field = "vector.x"
unit = "deg"

[streams.earth_roll]
topic = "/earth_sensor/roll"
field = "vector.x"
unit = "deg"

[reconstruct]
control = ["sun_yaw", "sun_pitch", "earth_roll"]
initial_attitude_xyzw = {q0}
"""


def test_reconstruct_writes_the_attitude_series(tmp_path: Path):
    scene, truth = _pass(40)
    sensors = _sensors(scene, truth)
    store = get_typestore(Stores.ROS2_HUMBLE)
    layout = plan_layout(store.fielddefs, 'geometry_msgs/msg/Vector3Stamped', Serialization.CDR)
    log = tmp_path / 'pass.mcap'
    t = scene.t_ns
    with open_mcap_writer(log) as writer:
        for sensor, topic in zip(
            sensors, ['/sun_sensor/yaw', '/sun_sensor/pitch', '/earth_sensor/roll'], strict=True
        ):
            value_deg = np.degrees(sensor.measure(scene, truth))
            cid = writer.add_channel(
                topic,
                'geometry_msgs/msg/Vector3Stamped',
                store.generate_msgdef('geometry_msgs/msg/Vector3Stamped', ros_version=2)[0],
            )
            cols = {
                'header.stamp.sec': t // 10**9,
                'header.stamp.nanosec': t % 10**9,
                'vector.x': value_deg,
            }
            writer.add_messages(cid, t + 3_000_000, encode_fixed(layout, cols, t.size, sensor.name))
    sun = scene.sun_gcrf[0]
    raan = np.degrees(np.arctan2(sun[1], sun[0]) - np.pi / 2)
    mission = tmp_path / 'mission.toml'
    mission.write_text(
        MISSION.format(raan_deg=repr(float(raan)), q0=[float(x) for x in truth[0].as_quat()])
    )
    out = tmp_path / 'out'
    res = subprocess.run(
        [
            sys.executable,
            '-m',
            'replay.cli',
            'reconstruct',
            str(log),
            '--config',
            str(mission),
            '-o',
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert '40 epochs: 40 solved' in res.stdout
    table = pq.read_table(out / 'attitude.parquet').to_pydict()
    est = Rotation.from_quat(np.column_stack([table[f'q_{a}'] for a in 'xyzw']))
    assert (est * truth.inv()).magnitude().max() < 1e-7
    assert np.array_equal(table['t_ns'], t)  # header stamps, not the late log times
    back = read_pass(out / 'attitude.mcap')
    assert len(back['/attitude']) == 40
    assert back['/attitude/solution']['status'].tolist() == [0] * 40
    assert (out / 'attitude.csv').read_text().startswith('t_ns,q_x,q_y,q_z,q_w')


def test_reconstruct_names_a_missing_stream(tmp_path: Path):
    mission = tmp_path / 'm.toml'
    mission.write_text(
        '[sensors.a]\ntype = "rate_gyro"\n[reconstruct]\ncontrol = ["a", "a", "a"]\n[orbit]\ntle = ["x", "y"]\n'
    )
    log = tmp_path / 'p.mcap'
    with open_mcap_writer(log):
        pass
    res = subprocess.run(
        [
            sys.executable,
            '-m',
            'replay.cli',
            'reconstruct',
            str(log),
            '--config',
            str(mission),
            '-o',
            str(tmp_path / 'o'),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 1
    assert (
        "m.toml: [streams.a]: expected a stream giving the sensor's readings, found none"
        in res.stderr
    )
