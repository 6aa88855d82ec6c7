"""Benchmark: ``marmotte replay`` of a 90-minute leo pass at 10 Hz, end to end, and ``--help``.

Both are timed as fresh processes (start-up, imports and numba's cached kernels included).
The peer is reading the same pass with the mcap library's own ROS 2 decoder (``mcap_ros2``,
one Python object per message), the step a replay written in plain Python would start with.
Then one more replay with ``--profile`` prints each step's time and the peak resident memory
of the process.

Run: python tests/bench/bench_replay.py [--runs 3]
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


def _timed(cmd: list[str]) -> float:
    a = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - a


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    args = parser.parse_args()
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from replay.simulation.pass_writer import write_pass

    with tempfile.TemporaryDirectory() as d:
        path, mission, _ = write_pass('leo', Path(d) / 'leo.mcap')
        cmd = [sys.executable, '-m', 'replay.cli', 'replay', str(path), '--config', str(mission)]
        _timed([*cmd, '--out', f'{d}/warm', '--quiet'])  # compile caches
        ours = statistics.median(
            _timed([*cmd, '--out', f'{d}/out{i}', '--quiet']) for i in range(args.runs)
        )

        def peer() -> float:
            a = time.perf_counter()
            with open(path, 'rb') as f:
                for _ in make_reader(
                    f, decoder_factories=[DecoderFactory()]
                ).iter_decoded_messages():
                    pass
            return time.perf_counter() - a

        theirs = statistics.median(peer() for _ in range(args.runs))
        profile = subprocess.run(
            [*cmd, '--out', f'{d}/profiled', '--quiet', '--profile'],
            check=True, capture_output=True, text=True,
        ).stderr  # fmt: skip
        helps = statistics.median(
            _timed([sys.executable, '-m', 'replay.cli', '--help']) for _ in range(args.runs)
        )
    print(
        f'replay of a 90-min leo pass (54,000 gyro samples, 5 sensors): {ours:.2f} s end to end '
        f'(median of {args.runs}); decoding alone with mcap_ros2: {theirs:.2f} s, ratio {theirs / ours:.2f}x'
    )
    print(f'marmotte --help: {helps:.3f} s (median of {args.runs})')
    print(profile, end='')


if __name__ == '__main__':
    main()
