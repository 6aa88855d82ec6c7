"""``marmotte demo``: write a realistic recorded pass, read it back through ingest, report.

The pass is a spacecraft spinning slowly about a wandering axis for ten minutes: a gyro
(``sensor_msgs/Imu`` at 10 Hz, with a constant bias and white noise) and a magnetometer
(``sensor_msgs/MagneticField`` at 5 Hz, a fixed inertial field seen in body axes) as a ROS 2
MCAP, plus the true attitude on a separate channel (``geometry_msgs/QuaternionStamped``,
``body_from_gcrf``, scalar-last). Two anomalies are planted: a 12 s gyro dropout and a
recorder clock jump of -0.5 s on the magnetometer. The report says whether ingest found them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from ingest.fixed_encoding import encode_fixed
from ingest.fixed_layout import Serialization, plan_layout
from ingest.mcap_writer import open_mcap_writer

T0_NS = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z
GYRO_BIAS = np.array([2e-4, -1e-4, 5e-5])  # rad/s
DROPOUT_S = (200.0, 212.0)
CLOCK_JUMP_S = 400.0


@dataclass(frozen=True)
class DemoTruth:
    """What was planted, to check the report against."""

    gyro_dropout_ns: tuple[int, int]
    clock_jump_ns: int
    gyro_bias: np.ndarray


def _stamps(t_ns: np.ndarray) -> dict[str, np.ndarray]:
    return {'header.stamp.sec': t_ns // 1_000_000_000, 'header.stamp.nanosec': t_ns % 1_000_000_000}


def write_demo_pass(path: Path, duration_s: float = 600.0, seed: int = 7) -> DemoTruth:
    """Write the demo pass to ``path`` (atomically) and return the planted anomalies."""
    rng = np.random.default_rng(seed)
    store = get_typestore(Stores.ROS2_HUMBLE)
    # Angular velocity of the body with respect to GCRF, in body axes (rad/s).
    t_fine = np.arange(0.0, duration_s + 0.05, 0.05)
    omega_body = np.column_stack(
        [
            0.02 * np.sin(2 * np.pi * t_fine / 300.0),
            0.015 * np.cos(2 * np.pi * t_fine / 450.0),
            0.03 + 0.005 * np.sin(2 * np.pi * t_fine / 120.0),
        ]
    )
    # Integrate gcrf_from_body' = gcrf_from_body * [omega_body]x with exact steps.
    steps = Rotation.from_rotvec(omega_body[:-1] * 0.05)
    gcrf_from_body = [Rotation.identity()]
    for step in steps:
        gcrf_from_body.append(gcrf_from_body[-1] * step)
    attitude = Rotation.concatenate(gcrf_from_body).inv()  # body_from_gcrf

    def at(t_s: np.ndarray) -> tuple[Rotation, np.ndarray]:
        idx = np.clip(np.round(t_s / 0.05).astype(int), 0, len(t_fine) - 1)
        return attitude[idx], omega_body[idx]

    with open_mcap_writer(path) as writer:
        # Gyro at 10 Hz, with the planted dropout.
        t_g = np.arange(0.0, duration_s, 0.1)
        t_g = t_g[(t_g < DROPOUT_S[0]) | (t_g >= DROPOUT_S[1])]
        _, w = at(t_g)
        gyro = w + GYRO_BIAS + rng.normal(0.0, 1e-4, w.shape)
        t_ns = T0_NS + np.round(t_g * 1e9).astype(np.int64)
        cols = {
            **_stamps(t_ns),
            **{f'angular_velocity.{a}': gyro[:, i] for i, a in enumerate('xyz')},
            'linear_acceleration.z': np.zeros(len(t_g)),
            'orientation_covariance': np.tile([-1.0] + [0.0] * 8, (len(t_g), 1)),
        }
        layout = plan_layout(store.fielddefs, 'sensor_msgs/msg/Imu', Serialization.CDR)
        cid = writer.add_channel(
            '/imu/data',
            'sensor_msgs/msg/Imu',
            store.generate_msgdef('sensor_msgs/msg/Imu', ros_version=2)[0],
        )
        writer.add_messages(cid, t_ns, encode_fixed(layout, cols, len(t_g), 'imu_link'))
        # Magnetometer at 5 Hz: a fixed 30 µT inertial field in body axes, with noise.
        t_m = np.arange(0.0, duration_s, 0.2)
        rot, _ = at(t_m)
        b_gcrf = np.array([18e-6, -6e-6, -23e-6])
        b_body = rot.apply(b_gcrf) + rng.normal(0.0, 5e-8, (len(t_m), 3))
        header_ns = T0_NS + np.round(t_m * 1e9).astype(np.int64)
        log_ns = header_ns + np.where(t_m >= CLOCK_JUMP_S, -500_000_000, 0)
        cols = {
            **_stamps(header_ns),
            **{f'magnetic_field.{a}': b_body[:, i] for i, a in enumerate('xyz')},
        }
        layout = plan_layout(store.fielddefs, 'sensor_msgs/msg/MagneticField', Serialization.CDR)
        cid = writer.add_channel(
            '/mag',
            'sensor_msgs/msg/MagneticField',
            store.generate_msgdef('sensor_msgs/msg/MagneticField', ros_version=2)[0],
        )
        writer.add_messages(cid, log_ns, encode_fixed(layout, cols, len(t_m), 'mag_link'))
        # Truth: body_from_gcrf, scalar-last.
        t_q = np.arange(0.0, duration_s, 1.0)
        rot, _ = at(t_q)
        q = rot.as_quat()
        t_ns = T0_NS + np.round(t_q * 1e9).astype(np.int64)
        cols = {**_stamps(t_ns), **{f'quaternion.{a}': q[:, i] for i, a in enumerate('xyzw')}}
        layout = plan_layout(
            store.fielddefs, 'geometry_msgs/msg/QuaternionStamped', Serialization.CDR
        )
        cid = writer.add_channel(
            '/truth/body_from_gcrf',
            'geometry_msgs/msg/QuaternionStamped',
            store.generate_msgdef('geometry_msgs/msg/QuaternionStamped', ros_version=2)[0],
        )
        writer.add_messages(cid, t_ns, encode_fixed(layout, cols, len(t_q), 'gcrf'))
    return DemoTruth(
        (T0_NS + int(DROPOUT_S[0] * 1e9) - 100_000_000, T0_NS + int(DROPOUT_S[1] * 1e9)),
        T0_NS + int(CLOCK_JUMP_S * 1e9),
        GYRO_BIAS,
    )


def run_demo(out: Path) -> list[str]:
    """Write the demo pass into ``out``, read it back, and return the report lines."""
    from ingest.inspection import inspect_log
    from ingest.read import read_pass

    out.mkdir(parents=True, exist_ok=True)
    path = out / 'demo_pass.mcap'
    truth = write_demo_pass(path)
    report = inspect_log(path)
    p = read_pass(path)
    lines = [
        f'wrote {path} ({path.stat().st_size / 1e3:.0f} kB, {report.message_count} messages, {report.duration_s:.1f} s)'
    ]
    for c in report.channels:
        lines.append(f'  {c.topic:<24} {c.schema:<38} {c.count:>6} msgs {c.rate_hz:6.2f} Hz')
    gyro = p['/imu/data']
    gaps = gyro.quality.gaps
    found = [g for g in gaps if abs(g.start_ns - truth.gyro_dropout_ns[0]) < 200_000_000]
    lines.append(
        f'gyro dropout planted at {(truth.gyro_dropout_ns[0] - T0_NS) / 1e9:.1f} s: '
        + (f'found, {found[0].duration_s:.1f} s gap' if found else 'NOT found')
    )
    mag = next(c for c in report.channels if c.topic == '/mag')
    from ingest.stream import TimeBasis

    by_header = p['/mag'].with_time_basis(TimeBasis.HEADER).quality
    lines.append(
        f'magnetometer clock jump planted at {CLOCK_JUMP_S:.1f} s: '
        + (
            f'found, {mag.backwards_in_file} log times going backwards in the file; in log-time order the '
            f'header stamps go backwards {by_header.backwards} times, first at '
            f'{(by_header.first_backwards_ns - T0_NS) / 1e9:.1f} s'
            if mag.backwards_in_file and by_header.first_backwards_ns
            else 'NOT found'
        )
    )
    w = np.column_stack([gyro[f'angular_velocity.{a}'] for a in 'xyz'])
    lines.append(
        f'gyro mean rate {np.linalg.norm(w.mean(axis=0)):.5f} rad/s over {len(gyro)} samples; '
        f'warnings: {len(report.warnings)}'
    )
    for warning in report.warnings:
        lines.append(f'  - {warning}')
    return lines
