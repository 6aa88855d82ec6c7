"""Benchmark: ``marmotte archive`` of 20 passes on a 2-worker LocalCluster against 1 worker.

The passes are a simulated leo series (30 minutes each, one corrupt file among them); each
run starts from an empty catalog and includes the cluster's start-up. The peer is the same
work on one worker, and the plain loop of replaying the passes one by one in this process.

Run: python tests/bench/bench_archive.py [--passes 20] [--duration 1800] [--runs 1]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--passes', type=int, default=20)
    parser.add_argument('--duration', type=float, default=1800.0)
    parser.add_argument('--runs', type=int, default=1)
    args = parser.parse_args()
    from replay.archive.pass_archive import archive, find_passes, replay_pass
    from replay.simulation.pass_writer import write_leo_series

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        _, mission, _ = write_leo_series(d / 'passes', args.passes - 1, duration_s=args.duration)
        (d / 'passes' / 'corrupt.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 4096)

        def timed(workers: int) -> float:
            shutil.rmtree(d / 'catalog', ignore_errors=True)
            a = time.perf_counter()
            report = archive(d / 'passes', mission, d / 'catalog', workers=workers)
            assert report.count('failed') == 1 and report.count('replayed') == args.passes - 1
            return time.perf_counter() - a

        def loop() -> float:
            a = time.perf_counter()
            for p in find_passes(d / 'passes'):
                replay_pass(str(p), str(mission), str(d / 'loop' / p.name), '-')
            return time.perf_counter() - a

        loop()  # compile caches warm for every process that follows
        one = statistics.median(timed(1) for _ in range(args.runs))
        two = statistics.median(timed(2) for _ in range(args.runs))
        plain = statistics.median(loop() for _ in range(args.runs))
    print(
        f'archive of {args.passes} passes ({args.duration:.0f} s each, one corrupt): '
        f'2 workers {two:.1f} s, 1 worker {one:.1f} s: {one / two:.2f}x '
        f'(one by one in this process: {plain:.1f} s, {plain / two:.2f}x)'
    )


if __name__ == '__main__':
    main()
