"""Benchmark: predicted attitude at 1,000,000 epochs.

1. Attitude laws (spin, Hipparcos scanning law, nadir pointing on a Kepler+J2 orbit) and
   Bois's analytic theory (orders 1 and 2, the Hipparcos model), attitude and rate; the peer
   is the same attitude built with scipy ``Rotation`` (from_euler, composition), for the theory
   the DOP853 integration of the same model with dense output at the same epochs.
2. AEM interpolation (Lagrange degree 7, Hermite with rates, SLERP) of a 600-node segment at
   1M epochs, against scipy's ``Slerp`` on the same nodes.

Run: python tests/bench/bench_predicted_attitude.py [--runs 3] [--epochs 1000000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def _median(fn, runs):
    times = []
    for _ in range(runs):
        a = time.perf_counter()
        fn()
        times.append(time.perf_counter() - a)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--epochs', type=int, default=1_000_000)
    args = parser.parse_args()
    from replay.prediction.attitude_laws import ScanningLaw, SpinLaw, nadir_pointing
    from replay.prediction.attitude_provider import interpolate_attitude
    from replay.prediction.bois_theory import (
        HIPPARCOS_C,
        HIPPARCOS_OMEGA,
        HIPPARCOS_TORQUE,
        BoisTheory,
    )
    from sensors.orbit import KeplerJ2Orbit
    from sensors.timescales import utc_ns_from_iso

    n = args.epochs
    t0 = utc_ns_from_iso('2026-06-21T06:00:00')
    t = t0 + np.arange(n, dtype=np.int64) * 10**8  # 10 Hz
    orbit = KeplerJ2Orbit.from_elements(t0, 7_078e3, 0.001, np.radians(98.2), 0.3, 0.0, 0.0)
    spin = SpinLaw((0.0, 0.6, 0.8), 0.1, t0)

    def spin_peer():
        angle = 0.1 * (t - t0) * 1e-9
        axis = Rotation.align_vectors([[0.0, 0.6, 0.8]], [[0.0, 0.0, 1.0]])[0]
        (axis * Rotation.from_euler('z', angle[:, None])).inv()

    rows = [
        ('spin law', lambda: spin.attitude(t), spin_peer),
        ('Hipparcos scanning law', lambda: ScanningLaw(t0).attitude(t), None),
        ('nadir pointing (Kepler+J2 orbit)', lambda: nadir_pointing(orbit).attitude(t), None),
    ]
    for order in (1, 2):
        theory = BoisTheory(
            250.0, 280.0, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, t0_ns=t0, order=order
        )
        theory.attitude(t[:2])
        rows.append((f'Bois theory, order {order}', lambda th=theory: th.attitude(t), None))
    for name, ours, peer in rows:
        o = _median(ours, args.runs)
        line = f'{name}: {n / o:,.0f} epochs/s ({o:.2f} s for {n:,})'
        if peer is not None:
            p = _median(peer, args.runs)
            line += f'; scipy Rotation construction {p:.2f} s, ratio {p / o:.1f}x'
        print(line + f' (median of {args.runs})')
    # the theory's peer: integrating the same equations, dense output at the same epochs
    from replay.prediction.bois_theory import integrate_euler_state

    theory = BoisTheory(
        250.0, 280.0, HIPPARCOS_C, HIPPARCOS_OMEGA, HIPPARCOS_TORQUE, t0_ns=t0, order=1
    )
    span = np.linspace(0.0, 600.0, n)
    ang, rates = theory.angles(t0 + (span * 1e9).astype(np.int64))
    o = _median(lambda: theory.angles(t0 + (span * 1e9).astype(np.int64)), args.runs)
    p = _median(
        lambda: integrate_euler_state(
            250.0, 280.0, HIPPARCOS_C, HIPPARCOS_TORQUE, ang[0], rates[0], span
        ),
        1,
    )
    print(
        f'Bois theory angles over 600 s: {o:.2f} s; DOP853 integration at the same {n:,} epochs {p:.2f} s, ratio {p / o:.1f}x'
    )

    nodes = t0 + np.arange(600, dtype=np.int64) * 10**10  # 10 s spacing
    truth = Rotation.from_rotvec(
        np.outer(np.arange(600) * 0.5, [0.2, 0.3, 0.9]) / np.linalg.norm([0.2, 0.3, 0.9])
    )
    q_nodes = truth.as_quat()
    w_nodes = np.tile(-np.array([0.2, 0.3, 0.9]) / np.linalg.norm([0.2, 0.3, 0.9]) * 0.05, (600, 1))
    tq = np.linspace(nodes[0], nodes[-1], n).astype(np.int64)
    slerp = Slerp((nodes - nodes[0]) * 1e-9, truth)
    p = _median(lambda: slerp((tq - nodes[0]) * 1e-9), args.runs)
    for method, degree, rates_ in (
        ('LAGRANGE', 7, None),
        ('HERMITE', 3, w_nodes),
        ('LINEAR', 1, None),
    ):
        o = _median(
            lambda m=method, d=degree, r=rates_: interpolate_attitude(
                nodes, q_nodes, tq, method=m, degree=d, node_omega=r
            ),
            args.runs,
        )
        print(
            f'AEM interpolation {method} {degree}: {o:.2f} s for {n:,} epochs (attitude and rate); scipy Slerp (attitude only) {p:.2f} s, ratio {p / o:.2f}x (median of {args.runs})'
        )


if __name__ == '__main__':
    main()
