"""Benchmark: orientation on every BROAD trial, ours against VQF, with BROAD's error measure.

Ours: ``reconstruct.imu_orientation.estimate_orientation`` with its defaults, causal and
smoothed. Peer, same data and same run: VQF (Laidig and Seel 2023, ``pip install vqf``),
causal (``VQF.updateBatch``) and offline (``offlineVQF``), both 9D with their defaults.
Score: RMS of the total error angle (no heading offset removed) over the ``movement`` samples,
degrees, as BROAD publishes it. Wall time per trial is printed as a ratio too.

Run: python tests/bench/bench_broad.py [--data DIR] [--trials 02,10]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

DEFAULT = Path(__file__).resolve().parents[3] / 'shared' / 'testdata' / 'imu-ground-truth' / 'broad'


def load(path: Path) -> dict:
    """The trial's IMU columns, truth (``enu_from_imu``, scalar last) and movement mask."""
    import h5py

    with h5py.File(path) as f:
        d = {k: np.ascontiguousarray(f[k][:]) for k in ('imu_gyr', 'imu_acc', 'imu_mag')}
        d['truth'] = f['opt_quat'][:][:, [1, 2, 3, 0]]
        d['movement'] = f['movement'][:].astype(bool).reshape(-1)
        d['rate'] = float(f.attrs['sampling_rate'])
    return d


def score(enu_from_imu: np.ndarray, d: dict) -> float:
    """BROAD's total RMSE, degrees."""
    from reconstruct.error_metrics import heading_inclination_errors

    return heading_inclination_errors(enu_from_imu, d['truth']).rms_deg(d['movement'])[0]


def ours(d: dict, smooth: bool) -> np.ndarray:
    from reconstruct.imu_orientation import estimate_orientation

    return estimate_orientation(d['imu_gyr'], d['imu_acc'], d['imu_mag'], d['rate'], smooth=smooth)


def vqf(d: dict, offline: bool) -> np.ndarray:
    from vqf import VQF, offlineVQF

    g, a, m, ts = d['imu_gyr'], d['imu_acc'], d['imu_mag'], 1.0 / d['rate']
    out = offlineVQF(g, a, m, ts) if offline else VQF(ts).updateBatch(g, a, m)
    return out['quat9D'][:, [1, 2, 3, 0]]


def timed(f, *args):
    t0 = time.perf_counter()
    out = f(*args)
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--data', type=Path, default=DEFAULT)
    parser.add_argument('--trials', default='', help='comma-separated trial numbers (all)')
    args = parser.parse_args()
    paths = sorted(args.data.glob('*.hdf5'))
    if args.trials:
        keep = set(args.trials.split(','))
        paths = [p for p in paths if p.name.split('_')[0] in keep]
    if not paths:
        sys.exit(f'bench_broad: expected BROAD trials (*.hdf5) in {args.data}, found none')
    ours(load(paths[0]), False)  # compile the filter's loop once, outside the timings
    rows = []
    print(
        f'{"trial":<44} {"ours causal":>11} {"ours smooth":>11} {"VQF causal":>10} {"VQF offline":>11}  smooth/VQF  time ours/VQF'
    )
    for path in paths:
        d = load(path)
        (qc, tc), (qs, ts) = timed(ours, d, False), timed(ours, d, True)
        (vc, tvc), (vo, tvo) = timed(vqf, d, False), timed(vqf, d, True)
        row = [score(q, d) for q in (qc, qs, vc, vo)]
        rows.append(row)
        print(
            f'{path.stem:<44} {row[0]:11.3f} {row[1]:11.3f} {row[2]:10.3f} {row[3]:11.3f}'
            f'  {row[1] / row[3]:10.2f}  {(tc + ts) / (tvc + tvo):8.1f}',
            flush=True,
        )
    mean = np.mean(rows, axis=0)
    worst = max(r[1] / r[3] for r in rows)
    print(
        f'{"mean of " + str(len(rows)) + " trials":<44} {mean[0]:11.3f} {mean[1]:11.3f} '
        f'{mean[2]:10.3f} {mean[3]:11.3f}  {mean[1] / mean[3]:10.2f}'
    )
    print(f'worst trial, ours smoothed / VQF offline: {worst:.2f}')


if __name__ == '__main__':
    main()
