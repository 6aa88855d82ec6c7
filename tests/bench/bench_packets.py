"""Benchmark: reading CCSDS space packets of a fixed-length layout.

One file of 1,000,000 IMU packets (APID 100, 26 octets: CUC 4+2, three float32 rates, a uint16
count) laid out by ``tests/ingest/packet_builder.py``'s header and time code, read by
``read_pass`` with its layout (framing, time code to UTC, ccsdspy decoding, calibration) against
a per-packet ``struct.unpack`` loop over the same bytes (header, length, time, fields) in the
same run. Medians of ``--runs``.

Run: python tests/bench/bench_packets.py [--runs 3] [--packets 1000000]
"""

from __future__ import annotations

import argparse
import statistics
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def _packets(n: int) -> bytes:
    from tests.ingest.packet_builder import primary_header

    header = np.frombuffer(
        b''.join(primary_header(100, i, 20) for i in range(min(n, 16384))), np.uint8
    )
    rows = np.zeros((n, 26), np.uint8)
    rows[:, :6] = np.resize(header.reshape(-1, 6), (n, 6))
    coarse = (2_200_000_000 + np.arange(n) // 10).astype('>u4')
    fine = ((np.arange(n) % 10) * 6554).astype('>u2')
    rates = np.random.default_rng(0).normal(0, 0.01, (n, 3)).astype('>f4')
    rows[:, 6:10] = coarse.view(np.uint8).reshape(n, 4)
    rows[:, 10:12] = fine.view(np.uint8).reshape(n, 2)
    rows[:, 12:24] = rates.view(np.uint8).reshape(n, 12)
    rows[:, 24:26] = (np.arange(n) % 4096).astype('>u2').view(np.uint8).reshape(n, 2)
    return rows.tobytes()


def _struct_loop(data: bytes) -> int:
    """The peer: one ``struct.unpack_from`` per header and per data field, packet by packet."""
    head = struct.Struct('>HHH')
    body = struct.Struct('>IHfffH')
    o = 0
    n = len(data)
    out = []
    while o + 6 <= n:
        w0, _, length = head.unpack_from(data, o)
        size = length + 7
        if (w0 & 0x7FF) == 100:
            coarse, fine, x, y, z, temp = body.unpack_from(data, o + 6)
            out.append((coarse + fine / 65536.0, x, y, z, temp * 0.03125 - 40.0))
        o += size
    return len(out)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--packets', type=int, default=1_000_000)
    args = parser.parse_args()
    from ingest.log_layout import read_layout
    from ingest.read import read_pass
    from tests.ingest.packet_builder import IMU_LAYOUT, STAR_CSV

    n = args.packets
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / 'layout.toml').write_text(IMU_LAYOUT)
        (d / 'star.csv').write_text(STAR_CSV)
        layouts = read_layout(d / 'layout.toml')
        path = d / 'imu.bin'
        data = _packets(n)
        path.write_bytes(data)
        read_pass(path, layouts=layouts)  # compile the framing once
        ours, peer = [], []
        for _ in range(args.runs):
            t = time.perf_counter()
            p = read_pass(path, layouts=layouts)
            ours.append(time.perf_counter() - t)
            assert len(p['imu']) == n
            t = time.perf_counter()
            assert _struct_loop(data) == n
            peer.append(time.perf_counter() - t)
    a, b = statistics.median(ours), statistics.median(peer)
    print(f'{n:,} fixed-length packets (26 octets), medians of {args.runs} runs')
    print(f'  read_pass with the layout:  {n / a:12,.0f} packets/s  ({a:.3f} s)')
    print(f'  struct.unpack loop (peer):  {n / b:12,.0f} packets/s  ({b:.3f} s)')
    print(f'  ratio: ours {b / a:.1f}x the peer')


if __name__ == '__main__':
    main()
