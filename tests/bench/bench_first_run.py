"""Benchmark: ``marmotte demo`` with an empty numba cache against a warm one, as a ratio.

The first run of a fresh install compiles every kernel the demo uses (numba writes them to its
cache); later runs load them. ``NUMBA_CACHE_DIR`` pointed at a new folder gives the first run;
the same folder again gives the second. Each run is a fresh process, timed end to end.

Run: python tests/bench/bench_first_run.py [--runs 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time


def _demo(cache: str, out: str) -> float:
    env = {**os.environ, 'NUMBA_CACHE_DIR': cache}
    a = time.perf_counter()
    subprocess.run(
        [sys.executable, '-m', 'replay.cli', 'demo', '--out', out],
        check=True, capture_output=True, env=env,
    )  # fmt: skip
    return time.perf_counter() - a


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    args = parser.parse_args()
    first, warm = [], []
    with tempfile.TemporaryDirectory() as d:
        for i in range(args.runs):
            cache = f'{d}/cache{i}'
            first.append(_demo(cache, f'{d}/first{i}'))
            warm.append(_demo(cache, f'{d}/warm{i}'))
    f, w = statistics.median(first), statistics.median(warm)
    print(
        f'marmotte demo: first run (empty numba cache) {f:.1f} s, second run (warm cache) '
        f'{w:.1f} s, ratio {f / w:.2f}x (median of {args.runs}; goal 1.3x)'
    )


if __name__ == '__main__':
    main()
