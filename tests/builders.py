"""Builders of realistic test logs (IMU and magnetometer streams) written through our writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore

from ingest.fixed_encoding import encode_fixed
from ingest.fixed_layout import Serialization, plan_layout
from ingest.mcap_writer import McapWriter, open_mcap_writer

STORE = get_typestore(Stores.ROS2_HUMBLE)
IMU = 'sensor_msgs/msg/Imu'
MAG = 'sensor_msgs/msg/MagneticField'


def imu_columns(
    n: int, t0_ns: int = 1_700_000_000_000_000_000, rate_hz: float = 100.0, seed: int = 1
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A slowly tumbling body: gyro, accelerometer and attitude quaternion columns."""
    rng = np.random.default_rng(seed)
    t_ns = t0_ns + np.round(np.arange(n) * 1e9 / rate_hz).astype(np.int64)
    t = (t_ns - t0_ns) * 1e-9
    omega = np.column_stack([0.01 * np.sin(0.1 * t), 0.02 * np.cos(0.05 * t), 0.005 + 0 * t])
    angle = 0.5 * t * 0.01
    cols = {
        'header.stamp.sec': t_ns // 1_000_000_000,
        'header.stamp.nanosec': t_ns % 1_000_000_000,
        'orientation.x': np.sin(angle) * 0.6,
        'orientation.y': np.sin(angle) * 0.8,
        'orientation.z': 0 * t,
        'orientation.w': np.cos(angle),
        'angular_velocity.x': omega[:, 0] + rng.normal(0, 1e-4, n),
        'angular_velocity.y': omega[:, 1] + rng.normal(0, 1e-4, n),
        'angular_velocity.z': omega[:, 2] + rng.normal(0, 1e-4, n),
        'linear_acceleration.x': rng.normal(0, 1e-3, n),
        'linear_acceleration.y': rng.normal(0, 1e-3, n),
        'linear_acceleration.z': 9.81 + rng.normal(0, 1e-3, n),
        'angular_velocity_covariance': np.tile(np.eye(3).ravel() * 1e-8, (n, 1)),
    }
    return t_ns, cols


def imu_payloads(n: int, **kwargs: object) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """(times, (n, size) CDR bytes, columns) for ``n`` Imu messages with frame_id ``imu_link``."""
    t_ns, cols = imu_columns(n, **kwargs)  # type: ignore[arg-type]
    layout = plan_layout(STORE.fielddefs, IMU, Serialization.CDR)
    return t_ns, encode_fixed(layout, cols, n, 'imu_link'), cols


def add_imu_channel(writer: McapWriter, topic: str = '/imu/data') -> int:
    text, _ = STORE.generate_msgdef(IMU, ros_version=2)
    return writer.add_channel(topic, IMU, text)


def write_imu_mcap(
    path: Path,
    n: int,
    *,
    chunk_size: int = 1 << 20,
    compression: str = 'zstd',
    block: int = 100_000,
) -> Path:
    """Write ``n`` Imu messages at 100 Hz to an indexed, chunked MCAP (memory stays bounded)."""
    with open_mcap_writer(path, chunk_size=chunk_size, compression=compression) as writer:
        cid = add_imu_channel(writer)
        for start in range(0, n, block):
            m = min(block, n - start)
            t_ns, payloads, _ = imu_payloads(
                m, t0_ns=1_700_000_000_000_000_000 + start * 10_000_000, seed=start
            )
            writer.add_messages(cid, t_ns, payloads)
    return path
