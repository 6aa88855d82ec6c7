"""Benchmark: vectorized vector and dihedral measurement models at 1,000,000 epochs.

Ours: one call over all epochs (``VectorSensor.measure``, ``DihedralSensor.measure``), the
Sun direction already in the scene (its ephemeris is timed separately). Peer: the same model
written per epoch with scipy (one ``Rotation`` and one ``apply`` per epoch), timed on 20,000
epochs and extrapolated. Median of several runs.

Run: python tests/bench/bench_sensor_models.py [--runs 5]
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

N = 1_000_000


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=5)
    args = parser.parse_args()
    from sensors.dihedral import DihedralSensor
    from sensors.orbit import KeplerJ2Orbit
    from sensors.scene import Scene
    from sensors.targets import SunTarget
    from sensors.timescales import utc_ns_from_iso
    from sensors.vector import VectorSensor

    t0 = utc_ns_from_iso('2026-01-01T00:00:00')
    t = t0 + np.arange(N, dtype=np.int64) * 100_000_000  # 10 Hz over 27.8 h
    orbit = KeplerJ2Orbit.from_elements(t0, 7.0e6, 0.001, 1.7, 0.3, 0.2, 0.1)
    a = time.perf_counter()
    scene = Scene.from_orbit(orbit, t)
    b = time.perf_counter()
    _ = scene.sun_gcrf
    c = time.perf_counter()
    print(f'scene: orbit {b - a:.2f} s, Sun ephemeris {c - b:.2f} s for {N:,} epochs')
    att = Rotation.random(N, random_state=1)
    vec = VectorSensor('v', reference=np.array([0.0, 0.0, 1.0]), target=SunTarget())
    dih = DihedralSensor(
        'd',
        sensitive=np.array([0.0, 0.0, 1.0]),
        zero_reference=np.array([1.0, 0.0, 0.0]),
        target=SunTarget(),
    )
    sun = scene.sun_gcrf - scene.r_gcrf
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    quats = att.as_quat()
    m = 20_000

    def peer_vector() -> float:
        start = time.perf_counter()
        for k in range(m):
            v = Rotation.from_quat(quats[k]).apply(sun[k])
            _ = np.arccos(np.clip(v[2] / np.linalg.norm(v), -1, 1))
        return m / (time.perf_counter() - start)

    def peer_dihedral() -> float:
        start = time.perf_counter()
        for k in range(m):
            v = Rotation.from_quat(quats[k]).apply(sun[k])
            _ = np.arctan2(v[1], v[0])
        return m / (time.perf_counter() - start)

    for name, sensor, peer in (('vector', vec, peer_vector), ('dihedral', dih, peer_dihedral)):
        ours, theirs = [], []
        for _ in range(args.runs):
            start = time.perf_counter()
            values = sensor.measure(scene, att)
            ours.append(N / (time.perf_counter() - start))
            assert values.shape == (N,)
            theirs.append(peer())
        o, p = statistics.median(ours), statistics.median(theirs)
        print(
            f'{name} measurements: ours {o:,.0f} /s, per-epoch scipy loop {p:,.0f} /s, ratio {o / p:.0f}x (median of {args.runs} runs)'
        )


if __name__ == '__main__':
    main()
