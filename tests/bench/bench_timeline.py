"""Benchmark: an attitude timeline (nadir, slew, inertial, slew, nadir) at 1M epochs.

Ours: ``AttitudeTimeline.attitude`` over 1,000,000 epochs of a 90-minute pass (each leg and
slew evaluated once on its epochs). Peer, in the same run: the same timeline answered epoch by
epoch (a Python loop over 10,000 epochs, scaled to 1M), as a provider without vectorization
would; and, as the floor, the nadir law alone over the 1M epochs. Medians of ``--runs``.

Run: python tests/bench/bench_timeline.py [--runs 3] [--epochs 1000000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--epochs', type=int, default=1_000_000)
    args = parser.parse_args()
    from tests.replay.prediction.test_attitude_timeline import T0, _timeline

    tl = _timeline('smooth')
    law = tl.legs[0].provider
    t = (T0 + np.linspace(0, 5400, args.epochs) * 1e9).astype(np.int64)
    loop_n = 10_000
    ours, floor, loop = [], [], []
    tl.attitude(t[:1000])
    for _ in range(args.runs):
        a = time.perf_counter()
        tl.attitude(t)
        ours.append(time.perf_counter() - a)
        a = time.perf_counter()
        law.attitude(t)
        floor.append(time.perf_counter() - a)
        sample = t[:: max(1, args.epochs // loop_n)][:loop_n]
        a = time.perf_counter()
        for x in sample:
            tl.attitude(x[None])
        loop.append((time.perf_counter() - a) * args.epochs / sample.size)
    o, f, p = statistics.median(ours), statistics.median(floor), statistics.median(loop)
    print(
        f'timeline of {len(tl.legs)} legs and {len(tl.transitions)} slews, {args.epochs:,} epochs, medians of {args.runs} runs'
    )
    print(f'  AttitudeTimeline.attitude:        {o:7.3f} s')
    print(f'  per-epoch loop (peer, scaled):    {p:7.1f} s   ratio: ours {p / o:,.0f}x faster')
    print(f'  nadir law alone (the floor):      {f:7.3f} s   ratio: ours {o / f:.2f}x its time')


if __name__ == '__main__':
    main()
