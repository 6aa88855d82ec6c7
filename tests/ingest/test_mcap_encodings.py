"""MCAP channels in json, protobuf and ros1msg encodings; indexed time windows."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.writer import Writer
from rosbags.typesys import Stores, get_typestore

from ingest.mcap_reader import McapReader
from ingest.read import read_pass
from tests.builders import write_imu_mcap


def test_json_channel_decodes_into_columns(tmp_path: Path):
    path = tmp_path / 'j.mcap'
    with path.open('wb') as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema('Sun', 'jsonschema', b'{}')
        cid = w.register_channel('/sun', 'json', sid)
        for i in range(5):
            w.add_message(
                cid,
                i * 10,
                json.dumps({'alpha': i * 0.5, 'vec': {'x': i, 'y': -i}}).encode(),
                i * 10,
            )
        w.finish()
    sun = read_pass(path)['/sun']
    assert sun['alpha'].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert sun['vec.y'].tolist() == [0, -1, -2, -3, -4]


def test_protobuf_channel_decodes_into_columns(tmp_path: Path):
    fds = descriptor_pb2.FileDescriptorSet()
    Timestamp.DESCRIPTOR.file.CopyToProto(fds.file.add())
    path = tmp_path / 'p.mcap'
    with path.open('wb') as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema('google.protobuf.Timestamp', 'protobuf', fds.SerializeToString())
        cid = w.register_channel('/clock', 'protobuf', sid)
        for i in range(4):
            w.add_message(cid, i, Timestamp(seconds=100 + i, nanos=7).SerializeToString(), i)
        w.finish()
    clock = read_pass(path)['/clock']
    assert [int(v) for v in clock['seconds']] == [100, 101, 102, 103]


def test_ros1msg_channel_in_mcap(tmp_path: Path):
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    text, _ = ros1.generate_msgdef('geometry_msgs/msg/Vector3Stamped', ros_version=1)
    msg = ros1.types['geometry_msgs/msg/Vector3Stamped'](
        header=ros1.types['std_msgs/msg/Header'](
            seq=1,
            stamp=ros1.types['builtin_interfaces/msg/Time'](sec=5, nanosec=6),
            frame_id='sun_sensor',
        ),
        vector=ros1.types['geometry_msgs/msg/Vector3'](x=1.0, y=2.0, z=3.0),
    )
    raw = bytes(ros1.serialize_ros1(msg, 'geometry_msgs/msg/Vector3Stamped'))
    path = tmp_path / 'r1.mcap'
    with path.open('wb') as f:
        w = Writer(f)
        w.start(profile='ros1')
        sid = w.register_schema('geometry_msgs/Vector3Stamped', 'ros1msg', text.encode())
        cid = w.register_channel('/sun', 'ros1', sid)
        for i in range(3):
            w.add_message(cid, i, raw, i)
        w.finish()
    sun = read_pass(path)['/sun']
    assert sun['vector.z'].tolist() == [3.0] * 3
    assert sun.frame_ids == ('sun_sensor',)
    assert sun.header_stamp_ns.tolist() == [5_000_000_006] * 3


@pytest.mark.parametrize('use_index', [True, False])
def test_time_window_is_half_open(tmp_path: Path, use_index: bool):
    path = write_imu_mcap(tmp_path / 'w.mcap', 5000, chunk_size=20_000)
    t0 = 1_700_000_000_000_000_000
    start, stop = t0 + 1_000 * 10_000_000, t0 + 2_000 * 10_000_000
    with McapReader(path, use_index=use_index) as reader:
        assert reader.indexed is use_index
        times = [m.log_time_ns for m in reader.iter_messages(start_ns=start, stop_ns=stop)]
    assert len(times) == 1000
    assert times[0] == start and times[-1] == stop - 10_000_000
    assert times == sorted(times)


def test_stream_columns_match_what_was_written(tmp_path: Path):
    from tests.builders import imu_columns

    path = write_imu_mcap(tmp_path / 'c.mcap', 2500, chunk_size=30_000, block=2500)
    _, cols = imu_columns(2500, seed=0)
    imu = read_pass(path, ['/imu/data'], ['angular_velocity', 'angular_velocity_covariance'])[
        '/imu/data'
    ]
    np.testing.assert_array_equal(imu['angular_velocity.y'], cols['angular_velocity.y'])
    np.testing.assert_array_equal(
        imu['angular_velocity_covariance'], cols['angular_velocity_covariance']
    )
    assert set(imu.columns) == {
        'angular_velocity.x',
        'angular_velocity.y',
        'angular_velocity.z',
        'angular_velocity_covariance',
    }
