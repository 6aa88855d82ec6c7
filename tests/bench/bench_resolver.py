"""Benchmark: three-setpoint resolution.

1. A 100,000-epoch pass at 10 Hz (Earth-pointing, dawn–dusk orbit, a yaw wobble) with two vector
   setpoints (Sun aspect angle, Canopus angle) and one dihedral sun-sensor angle, resolved with
   ``resolve_pass`` (block shortcut first, full scan when it fails), against a per-epoch loop of
   scipy ``Rotation.align_vectors`` on the same two vectors, measured in the same run.
2. For each law type with kinematic setpoints (GGK: Earth roll, pitch and a yaw gyro; GKK: the
   Earth roll and two gyros; KKK: three gyros), a 100,000-epoch pass at 10 Hz (the
   tests' own truth, ``tests/reconstruct/test_chain_shortcut.py``) through the chained
   shortcut, against the per-epoch resolver (``ThreeSetpointResolver.solve`` from the previous
   epoch's solution, MARMOTTES's own loop) on its first 300 epochs, in the same run.
3. Solutions per second of the full family scan (no shortcut) for each control-law type, 100
   random triples each (a poor extrapolation, so every one is scanned), compiled
   (``scan_kernel``) against the numpy reference (``ThreeSetpointResolver(compiled=False)``,
   the same arithmetic on ``Dual`` arrays, as the resolver ran before) in the same run.

Run: python tests/bench/bench_resolver.py [--runs 3] [--epochs 100000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--epochs', type=int, default=100_000)
    args = parser.parse_args()
    from reconstruct.pass_resolution import resolve_pass
    from reconstruct.resolver import Geometric, Kinematic, PreviousState, ThreeSetpointResolver
    from sensors.targets import CANOPUS, SunTarget
    from tests.reconstruct.test_block_branches import _case

    n = args.epochs
    # the pass of the block-shortcut tests (Earth pointing, dawn–dusk orbit, 3° yaw wobble)
    sensors, values, scene, truth, _ = _case(0, n)
    sun_in = SunTarget().direction_gcrf(scene)
    star_in = CANOPUS.direction_gcrf(scene)
    sun_b, star_b = truth.apply(sun_in), truth.apply(star_in)

    ours, peer = [], []
    for _ in range(args.runs):
        a = time.perf_counter()
        series = resolve_pass(sensors, values, scene, initial=truth[0])
        ours.append(n / (time.perf_counter() - a))
        m = min(n, 20_000)
        a = time.perf_counter()
        for k in range(m):
            Rotation.align_vectors(
                np.array([sun_b[k], star_b[k]]), np.array([sun_in[k], star_in[k]])
            )
        peer.append(m / (time.perf_counter() - a))
    err = (Rotation.from_quat(series.body_from_gcrf_xyzw) * truth.inv()).magnitude()
    o, p = statistics.median(ours), statistics.median(peer)
    print(
        f'pass of {n:,} epochs: {int(series.solved.sum()):,} solved ({int((series.status == 1).sum())} ambiguous), max error {np.nanmax(err):.1e} rad'
    )
    print(
        f'resolution: ours {o:,.0f} epochs/s, per-epoch scipy align_vectors loop {p:,.0f} epochs/s, ratio {o / p:.1f}x (median of {args.runs} runs)'
    )

    resolver = ThreeSetpointResolver()
    _mixed_laws(n, args.runs, resolver)
    rng = np.random.default_rng(0)

    def unit() -> np.ndarray:
        u = rng.normal(size=3)
        return u / np.linalg.norm(u)

    reference = ThreeSetpointResolver(compiled=False)
    for kinds in ('GGG', 'GGK', 'GKK', 'KKK'):
        cases = []
        for _ in range(100):
            q0 = Rotation.random(random_state=rng)
            omega = unit() * 0.1
            truth1 = Rotation.from_rotvec(-omega * 0.5) * q0
            prev = PreviousState(q0, omega + unit() * 0.05, 0.5)  # a poor extrapolation: full scan
            sps = []
            for k in kinds:
                ax = unit()
                if k == 'G':
                    u = unit()
                    sps.append(
                        Geometric(
                            u, ax, float(np.arccos(np.clip(truth1.apply(u) @ ax, -1, 1))), 1e-10
                        )
                    )
                else:
                    sps.append(Kinematic(ax, float(omega @ ax), 1e-12))
            cases.append((sps, prev))
        for sps, prev in cases[:3]:  # compiled before the clock starts
            resolver.solve(sps, prev)
        ours, peer = [], []
        for _ in range(args.runs):
            a = time.perf_counter()
            for sps, prev in cases:
                resolver.solve(sps, prev)
            ours.append(len(cases) / (time.perf_counter() - a))
            a = time.perf_counter()
            for sps, prev in cases[:20]:
                reference.solve(sps, prev)
            peer.append(20 / (time.perf_counter() - a))
        o, p = statistics.median(ours), statistics.median(peer)
        print(
            f'full scan {kinds}: {o:,.0f} solutions/s compiled (scan_kernel), numpy reference '
            f'{p:,.1f} solutions/s, ratio {o / p:.0f}x (median of {args.runs} runs)'
        )


def _mixed_laws(n: int, runs: int, resolver) -> None:
    """Each law with kinematic setpoints over an n-epoch pass: the chain against per-epoch."""
    from reconstruct.pass_resolution import resolve_pass
    from reconstruct.resolver import Geometric, Kinematic, PreviousState
    from sensors.setpoints import KinematicSetpoint
    from tests.reconstruct.test_chain_shortcut import _earth, _gyro, _pass

    scene, truth, omega = _pass(n)
    laws = {
        'GGK': [_earth('roll', [1, 0, 0]), _earth('pitch', [0, 1, 0]), _gyro('yaw', [0, 0, 1])],
        'GKK': [_earth('roll', [1, 0, 0]), _gyro('gy', [0, 1, 0]), _gyro('gz', [0, 0, 1])],
        'KKK': [_gyro('gx', [1, 0, 0]), _gyro('gy', [0, 1, 0]), _gyro('gz', [0, 0, 1])],
    }  # fmt: skip
    for name, sensors in laws.items():
        values = np.column_stack(
            [s.measure_rate(omega) if s.kind.value == 'kinematic' else s.measure(scene, truth)
             for s in sensors]
        )  # fmt: skip
        rates, series = [], None
        for _ in range(runs):
            a = time.perf_counter()
            series = resolve_pass(
                sensors, values, scene, initial=truth[0], initial_omega_body=omega[0]
            )
            rates.append(n / (time.perf_counter() - a))
        ok = series.solved
        err = (Rotation.from_quat(series.body_from_gcrf_xyzw[ok]) * truth[ok].inv()).magnitude()
        # the peer: MARMOTTES's per-epoch loop, each epoch from the previous solution
        m = 300
        sps = [s.setpoint(values[:m, j], scene.take(np.arange(m))) for j, s in enumerate(sensors)]
        prev_att, prev_w = truth[0], omega[0]
        a = time.perf_counter()
        for i in range(1, m):
            row = [
                Kinematic.from_setpoint(sp, i) if isinstance(sp, KinematicSetpoint)
                else Geometric.from_setpoint(sp, i, threshold=1e-9)
                for sp in sps
            ]  # fmt: skip
            sol = resolver.solve(row, PreviousState(prev_att, prev_w, 0.1))
            if sol.body_from_gcrf is not None:
                prev_att, prev_w = sol.body_from_gcrf, sol.omega_body
        peer = (m - 1) / (time.perf_counter() - a)
        o = statistics.median(rates)
        print(
            f'{name} pass of {n:,} epochs: {int(ok.sum()):,} solved '
            f'(statuses {np.bincount(series.status).tolist()}), max error '
            f'{np.nanmax(err):.1e} rad; shortcut {o:,.0f} epochs/s, per-epoch resolver '
            f'{peer:,.1f} epochs/s, ratio {o / peer:,.0f}x'
        )


if __name__ == '__main__':
    main()
