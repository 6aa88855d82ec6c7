"""Benchmark: a 10M-row long-form Parquet parameter table, read in bounded memory.

The table (``time, parameter, raw, engineering``; 10 parameters at 100 Hz each, 1,000,000 rows
per row group) is written with pyarrow's ``ParquetWriter`` group by group, then read in a child
process by ``read_pass`` (every parameter, every column) and, as the peer, by
``pyarrow.parquet.read_table`` followed by a pandas-free group-by (what a user would write with
pyarrow alone). Each child prints its wall time and peak resident memory (``ru_maxrss``);
medians of ``--runs``. Goal: ours under 500 MB.

Second figure: decimal seconds written as text (``1419120018.123456789``), the time column of
CSV tables, parsed to exact int64 ns by ``_parse_seconds_text`` (pyarrow kernels) against the
loop a user would write (split each string at the point, ``int`` both parts), median of
``--runs`` on ``--seconds-rows`` strings; both must give the same ns.

Run: python tests/bench/bench_tables.py [--runs 3] [--rows 10000000] [--seconds-rows 1000000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]
PARAMS = [f'P{i:02d}' for i in range(10)]

OURS = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
from ingest.read import read_pass
t = time.perf_counter()
p = read_pass({path!r})
n = sum(len(s) for s in p.streams.values())
print(json.dumps({{'s': time.perf_counter() - t, 'rows': n,
                  'peak_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""

PEER = """
import json, resource, time
import numpy as np, pyarrow.compute as pc, pyarrow.parquet as pq
t = time.perf_counter()
table = pq.read_table({path!r})
coded = pc.dictionary_encode(table.column('parameter')).combine_chunks()
codes = np.asarray(coded.indices)
times = table.column('time').cast('int64').to_numpy()
values = table.column('engineering').to_numpy()
raw = table.column('raw').to_numpy()
out = {{name: (times[codes == k], values[codes == k], raw[codes == k])
        for k, name in enumerate(coded.dictionary.to_pylist())}}
n = sum(len(v[0]) for v in out.values())
print(json.dumps({{'s': time.perf_counter() - t, 'rows': n,
                  'peak_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def _write(path: Path, rows: int) -> None:
    group = 1_000_000
    schema = pa.schema(
        [('time', pa.timestamp('ns', tz='UTC')), ('parameter', pa.string()),
         ('raw', pa.int64()), ('engineering', pa.float64())]
    )  # fmt: skip
    rng = np.random.default_rng(0)
    with pq.ParquetWriter(path, schema) as writer:
        for start in range(0, rows, group):
            n = min(group, rows - start)
            i = np.arange(start, start + n)
            t = 1_767_225_600_000_000_000 + (i // len(PARAMS)) * 10_000_000
            names = np.asarray(PARAMS, dtype=object)[i % len(PARAMS)]
            raw = rng.integers(0, 4096, n)
            table = pa.table(
                {'time': pa.array(t, pa.timestamp('ns', tz='UTC')), 'parameter': pa.array(names),
                 'raw': pa.array(raw), 'engineering': pa.array(raw * 0.01)},
                schema=schema,
            )  # fmt: skip
            writer.write_table(table)


def _seconds_loop(texts: list[str]) -> np.ndarray:
    """The peer: each string split at its point, both parts as integers, one by one."""
    out = np.empty(len(texts), dtype=np.int64)
    for i, text in enumerate(texts):
        whole, _, frac = text.strip().partition('.')
        sign = -1 if whole.startswith('-') else 1
        out[i] = sign * (abs(int(whole)) * 1_000_000_000 + int(frac.ljust(9, '0') or 0))
    return out


def _bench_seconds(rows: int, runs: int) -> None:
    """Decimal-seconds text to ns: ours against the one-by-one loop, medians of ``runs``."""
    import time

    sys.path.insert(0, str(ROOT))
    from ingest.parameter_table import _parse_seconds_text

    rng = np.random.default_rng(1)
    ns = 1_419_120_018_000_000_000 + np.sort(rng.integers(0, 86_400 * 10**9, rows))
    texts = [
        f'{t // 10**9}.{t % 10**9:09d}'[: 11 + int(k)]
        for t, k in zip(ns, rng.integers(1, 10, rows), strict=True)
    ]
    col = pa.array(texts)
    ours, peer = [], []
    for _ in range(runs):
        t = time.perf_counter()
        got, ok = _parse_seconds_text(col)
        ours.append(time.perf_counter() - t)
        t = time.perf_counter()
        want = _seconds_loop(texts)
        peer.append(time.perf_counter() - t)
    assert ok.all() and np.array_equal(got, want)
    o, p = statistics.median(ours), statistics.median(peer)
    print(f'{rows:,} decimal-seconds strings to int64 ns (1 to 9 decimals), medians of {runs} runs')
    print(f'  _parse_seconds_text:  {o:6.3f} s ({rows / o / 1e6:.2f}M/s)')
    print(f'  one-by-one loop:      {p:6.3f} s ({rows / p / 1e6:.2f}M/s)')
    print(f"  ratio: ours {p / o:.1f}x the loop's speed")


def _child(code: str) -> dict:
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--rows', type=int, default=10_000_000)
    parser.add_argument('--seconds-rows', type=int, default=1_000_000)
    args = parser.parse_args()
    _bench_seconds(args.seconds_rows, args.runs)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'tm.parquet'
        _write(path, args.rows)
        size = path.stat().st_size / 2**20
        ours = [_child(OURS.format(root=str(ROOT), path=str(path))) for _ in range(args.runs)]
        peer = [_child(PEER.format(path=str(path))) for _ in range(args.runs)]
    assert all(r['rows'] == args.rows for r in ours + peer)
    med = lambda runs, k: statistics.median(r[k] for r in runs)  # noqa: E731
    print(
        f'{args.rows:,}-row long-form Parquet table ({size:.0f} MiB), medians of {args.runs} runs'
    )
    print(
        f'  read_pass:                 {med(ours, "s"):6.2f} s, peak {med(ours, "peak_mb"):6.0f} MB'
    )
    print(
        f'  pyarrow read_table (peer): {med(peer, "s"):6.2f} s, peak {med(peer, "peak_mb"):6.0f} MB'
    )
    print(
        f"  ratio: ours {med(peer, 's') / med(ours, 's'):.2f}x the peer's speed, "
        f'{med(ours, "peak_mb") / med(peer, "peak_mb"):.2f}x its peak memory'
    )


if __name__ == '__main__':
    main()
