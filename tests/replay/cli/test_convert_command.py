"""``marmotte convert``: MCAP → ROS 1 → ROS 2 → MCAP keeps every message; refusals name the channel."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from google.protobuf import descriptor_pb2
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.writer import Writer

from ingest.read import read_pass
from ingest.sniff import open_log
from replay.simulation.pass_writer import write_pass
from tests.ingest.packet_builder import IMU_LAYOUT, STAR_CSV, ImuSample, imu_packet


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, '-m', 'replay.cli', *args], capture_output=True, text=True, check=False
    )


def _messages(path):
    with open_log(path) as r:
        return sorted((m.channel.topic, m.log_time_ns, m.data) for m in r.iter_messages())


@pytest.fixture(scope='module')
def leo(tmp_path_factory):
    d = tmp_path_factory.mktemp('leo')
    path, _, _ = write_pass('leo', d / 'leo.mcap', duration_s=60.0, planted=())
    return path


@pytest.mark.parametrize('ros2', ['rosbag2', 'rosbag2-mcap'])
def test_mcap_to_ros1_to_ros2_to_mcap_keeps_every_message(leo, tmp_path, ros2):
    steps = [
        (str(leo), str(tmp_path / 'a.bag'), []),
        (str(tmp_path / 'a.bag'), str(tmp_path / 'b'), ['--to', ros2]),
        (str(tmp_path / 'b'), str(tmp_path / 'c.mcap'), []),
    ]
    for src, out, extra in steps:
        done = run('convert', src, '-o', out, *extra)
        assert done.returncode == 0, done.stderr
        assert 'messages on 8 channels' in done.stdout
    before, after = _messages(leo), _messages(tmp_path / 'c.mcap')
    assert len(before) == len(after) > 1000
    assert before == after  # bytes and log times, every message
    with open_log(tmp_path / 'b') as r:
        assert r.format_name == 'rosbag2'


def test_a_protobuf_channel_into_a_ros_bag_is_refused_by_name(tmp_path):
    fds = descriptor_pb2.FileDescriptorSet()
    Timestamp.DESCRIPTOR.file.CopyToProto(fds.file.add())
    path = tmp_path / 'p.mcap'
    with path.open('wb') as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema('google.protobuf.Timestamp', 'protobuf', fds.SerializeToString())
        cid = w.register_channel('/clock', 'protobuf', sid)
        w.add_message(cid, 1, Timestamp(seconds=100).SerializeToString(), 1)
        w.finish()
    done = run('convert', str(path), '-o', str(tmp_path / 'p.bag'))
    assert done.returncode == 1
    assert "channel '/clock' (google.protobuf.Timestamp, protobuf)" in done.stderr
    assert 'Traceback' not in done.stderr and not (tmp_path / 'p.bag').exists()


def test_packets_become_json_channels_foxglove_opens(tmp_path):
    (tmp_path / 'layout.toml').write_text(IMU_LAYOUT)
    (tmp_path / 'star.csv').write_text(STAR_CSV)
    t0 = 1_767_225_600_000_000_000
    data = b''.join(
        imu_packet(i, ImuSample(t0 + i * 10**8, (0.5, -0.25, 0.125), i)) for i in range(20)
    )
    (tmp_path / 'pass.bin').write_bytes(data)
    done = run(
        'convert',
        str(tmp_path / 'pass.bin'),
        '--layout',
        str(tmp_path / 'layout.toml'),
        '-o',
        str(tmp_path / 'p.mcap'),
    )
    assert done.returncode == 0, done.stderr
    p = read_pass(tmp_path / 'p.mcap')
    imu = p['imu']
    assert list(imu['GYRO'][0]) == [0.5, -0.25, 0.125] and imu['raw.TEMP'].tolist() == list(
        range(20)
    )
    with open_log(tmp_path / 'p.mcap') as r:
        channel = next(iter(r.channels.values()))
        assert channel.encoding == 'json' and channel.schema_encoding == 'jsonschema'
        assert 'GYRO' in json.loads(channel.schema_data)['properties']


def test_an_existing_ros2_output_is_refused_before_work(leo, tmp_path):
    (tmp_path / 'b').mkdir()
    done = run('convert', str(leo), '-o', str(tmp_path / 'b'))
    assert done.returncode == 1 and 'Traceback' not in done.stderr
