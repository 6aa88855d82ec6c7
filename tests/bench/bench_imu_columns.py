"""Benchmark: decoding selected Imu fields of a 1M-message zstd MCAP into numpy columns.

Ours (chunk-wise vectorized decoding) against, in the same run and on the same file:
- mcap_ros2's DecoderFactory, decoding each message (``iter_decoded_messages``);
- rosbags' ``deserialize_cdr`` on each message's bytes.
Peers are timed on a sample of messages and their rate is extrapolated (decoding every one
of 1M messages with them takes minutes). Process start-up is excluded; the file is read once
before timing so every reader sees a warm page cache.

Then peak memory: reading 1M and 10M messages chunk by chunk (a running sum of the columns),
each in a fresh process, peak RSS reported.

Run: python tests/bench/bench_imu_columns.py [--runs 5] [--skip-memory]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

FIELDS = ['angular_velocity', 'linear_acceleration', 'orientation']


def ours(path: Path) -> tuple[float, int]:
    from ingest.mcap_reader import McapReader
    from ingest.read import iter_stream_pieces

    t0 = time.perf_counter()
    n = 0
    with McapReader(path) as reader:
        for piece in iter_stream_pieces(reader, ['/imu/data'], FIELDS):
            n += len(piece)
    return time.perf_counter() - t0, n


def _selected_fields(msg: object) -> tuple[float, ...]:
    """The ten values ours decodes into columns, read from a peer's message object."""
    av, la, q = msg.angular_velocity, msg.linear_acceleration, msg.orientation  # type: ignore[attr-defined]
    return (av.x, av.y, av.z, la.x, la.y, la.z, q.x, q.y, q.z, q.w)


def peer_mcap_ros2(path: Path, sample: int) -> float:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        t0 = time.perf_counter()
        n = 0
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/imu/data']):
            _selected_fields(msg)
            n += 1
            if n >= sample:
                break
        return n / (time.perf_counter() - t0)


def peer_rosbags(path: Path, sample: int) -> float:
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    with path.open('rb') as f:
        reader = make_reader(f)
        t0 = time.perf_counter()
        n = 0
        for _, _, message in reader.iter_messages(topics=['/imu/data']):
            msg = ts.deserialize_cdr(message.data, 'sensor_msgs/msg/Imu')
            _selected_fields(msg)
            n += 1
            if n >= sample:
                break
        return n / (time.perf_counter() - t0)


MEMORY_PROBE = r"""
import resource, sys
sys.path.insert(0, sys.argv[2])
from ingest.mcap_reader import McapReader
from ingest.read import iter_stream_pieces
import numpy as np
total = np.zeros(3)
n = 0
with McapReader(sys.argv[1]) as reader:
    for piece in iter_stream_pieces(reader, ['/imu/data'], ['angular_velocity']):
        total += np.array([piece['angular_velocity.' + a].sum() for a in 'xyz'])
        n += len(piece)
print(n, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_rss_mb(path: Path) -> tuple[int, float]:
    root = str(Path(__file__).resolve().parents[2])
    out = subprocess.run(
        [sys.executable, '-c', MEMORY_PROBE, str(path), root],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    return int(out[0]), int(out[1]) / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=5)
    parser.add_argument(
        '--sample', type=int, default=30_000, help='messages each peer decodes per run'
    )
    parser.add_argument('--skip-memory', action='store_true')
    args = parser.parse_args()
    from tests.builders import write_imu_mcap

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'imu_1m.mcap'
        t0 = time.perf_counter()
        write_imu_mcap(path, 1_000_000)
        print(
            f'wrote {path.stat().st_size / 1e6:.1f} MB with 1,000,000 sensor_msgs/Imu in {time.perf_counter() - t0:.1f} s'
        )
        path.read_bytes()
        ours_rates, ros2_rates, rb_rates = [], [], []
        for _ in range(args.runs):
            dt, n = ours(path)
            assert n == 1_000_000
            ours_rates.append(n / dt)
            ros2_rates.append(peer_mcap_ros2(path, args.sample))
            rb_rates.append(peer_rosbags(path, args.sample))
        o, a, b = (statistics.median(x) for x in (ours_rates, ros2_rates, rb_rates))
        print(
            f'imu columns: ours {o:,.0f} msg/s, mcap_ros2 {a:,.0f} msg/s, ratio {o / a:.1f}x (median of {args.runs} runs)'
        )
        print(
            f'imu columns: ours {o:,.0f} msg/s, rosbags deserialize_cdr {b:,.0f} msg/s, ratio {o / b:.1f}x (median of {args.runs} runs)'
        )
        print(f'ours: 1M messages in {1e6 / o:.3f} s')
        if args.skip_memory:
            return
        n1, rss1 = peak_rss_mb(path)
        big = Path(tmp) / 'imu_10m.mcap'
        t0 = time.perf_counter()
        write_imu_mcap(big, 10_000_000)
        print(
            f'wrote {big.stat().st_size / 1e6:.1f} MB with 10,000,000 messages in {time.perf_counter() - t0:.1f} s'
        )
        n10, rss10 = peak_rss_mb(big)
        print(
            f'peak RSS reading chunk by chunk: {n1:,} msgs {rss1:.1f} MB, {n10:,} msgs {rss10:.1f} MB, difference {rss10 - rss1:.1f} MB'
        )


if __name__ == '__main__':
    main()
