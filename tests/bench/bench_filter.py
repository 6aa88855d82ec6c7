"""Benchmark: filter and smoother over a 90-minute pass at 10 Hz (gyro + two vector sensors).

Ours: the MEKF (compiled loop, compiled once and cached beforehand) and the RTS smoother over
54,000 steps. Peer, same data: a straightforward filterpy ``UnscentedKalmanFilter`` loop
(rotation-vector state, additive), timed on the first 3,000 steps, as steps per second.

Second part, gyro + star tracker only, on the pass of ``tests/replay/analysis/
test_defaults_survive.py`` (written apart from the simulator: 100 minutes, the attitude from
GCRF passing 180°, a 0.02°/s bias step at 2000 s, a 600 s tracker outage from 3000 s): our
MEKF with its defaults and with a noise model matched to the gyro, against Basilisk's
``inertialUKF`` (``pip install bsk``, benchmark-only; ``basilisk_peer``) with its process
noise tuned on this pass (the best of a small grid, printed). Accuracy against the truth
(RMS over the pass, RMS outside the outage, largest error) and steps per second.

Run: python tests/bench/bench_filter.py [--runs 5] [--skip-basilisk]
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
    parser.add_argument('--runs', type=int, default=5)
    parser.add_argument('--skip-basilisk', action='store_true')
    args = parser.parse_args()
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    from reconstruct.attitude_filter import FilterSettings, VectorMeasurements, run_mekf
    from reconstruct.attitude_smoother import rts_smooth

    rng = np.random.default_rng(0)
    n, dt = 54_000, 0.1
    t = np.arange(n, dtype=np.int64) * 10**8
    angle = np.outer(np.arange(n) * dt, [1e-3, -5e-4, 1.1e-3])
    truth = Rotation.from_rotvec(angle)
    rate = np.vstack([-(truth[1:] * truth[:-1].inv()).as_rotvec() / dt, np.zeros((1, 3))])
    gyro = rate + [2e-4, -1e-4, 3e-4] + rng.normal(size=(n, 3)) * 2e-4 / np.sqrt(dt)
    r1, r2 = np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8])
    v1 = truth.apply(r1) + rng.normal(size=(n, 3)) * 2e-3
    v2 = truth.apply(r2) + rng.normal(size=(n, 3)) * 5e-3
    meas = [VectorMeasurements('sun', r1, v1, 2e-3), VectorMeasurements('mag', r2, v2, 5e-3)]
    settings = FilterSettings(gyro_noise=2e-4, bias_walk=1e-6)
    run_mekf(
        t[:10],
        gyro[:10],
        [VectorMeasurements(m.name, m.reference, m.body[:10], m.sigma) for m in meas],
        truth[0].as_quat(),
        settings=settings,
    )
    times = []
    for _ in range(args.runs):
        a = time.perf_counter()
        rec = run_mekf(t, gyro, meas, truth[0].as_quat(), settings=settings)
        rts_smooth(rec)
        times.append(time.perf_counter() - a)
    ours = statistics.median(times)
    # the same with the gyro's scale factors and misalignments estimated (15 states)
    calibrating = FilterSettings(
        gyro_noise=2e-4, bias_walk=1e-6, scale_factor=True, misalignment=True
    )
    run_mekf(t[:10], gyro[:10], [VectorMeasurements(m.name, m.reference, m.body[:10], m.sigma)
             for m in meas], truth[0].as_quat(), settings=calibrating)  # fmt: skip
    times15 = []
    for _ in range(args.runs):
        a = time.perf_counter()
        rts_smooth(run_mekf(t, gyro, meas, truth[0].as_quat(), settings=calibrating))
        times15.append(time.perf_counter() - a)
    ours15 = statistics.median(times15)

    def fx(x, dt_, u):
        q = Rotation.from_rotvec(x[:3])
        q = Rotation.from_rotvec(-(u - x[3:]) * dt_) * q
        return np.concatenate([q.as_rotvec(), x[3:]])

    def hx(x):
        q = Rotation.from_rotvec(x[:3])
        return np.concatenate([q.apply(r1), q.apply(r2)])

    points = MerweScaledSigmaPoints(6, alpha=1e-3, beta=2.0, kappa=0.0)
    ukf = UnscentedKalmanFilter(dim_x=6, dim_z=6, dt=dt, hx=hx, fx=fx, points=points)
    ukf.x = np.concatenate([truth[0].as_rotvec(), np.zeros(3)])
    ukf.P = np.diag([1e-2] * 3 + [1e-5] * 3)
    ukf.Q = np.diag([4e-9] * 3 + [1e-13] * 3)
    ukf.R = np.diag([4e-6] * 3 + [2.5e-5] * 3)
    m = 3000
    a = time.perf_counter()
    for k in range(1, m):
        ukf.predict(u=gyro[k - 1])
        ukf.update(np.concatenate([v1[k], v2[k]]))
    peer_rate = (m - 1) / (time.perf_counter() - a)
    print(
        f'filter + smoother over {n:,} steps (90 min at 10 Hz, gyro + 2 vector sensors): {ours:.2f} s = {n / ours:,.0f} steps/s (median of {args.runs})'
    )
    print(
        f'  with gyro scale factors and misalignments (15 states): {ours15:.2f} s = {n / ours15:,.0f} steps/s'
    )
    print(
        f'filterpy UnscentedKalmanFilter loop, same data: {peer_rate:,.0f} steps/s (filter only); ratio {n / ours / peer_rate:.0f}x'
    )
    tracker_pass(args.skip_basilisk)


def _accuracy(truth, q, t_s, outage) -> str:
    e = np.degrees((Rotation.from_quat(truth) * Rotation.from_quat(q).inv()).magnitude()) * 3600
    e, t_s = e[10:], t_s[10:]  # Basilisk's first outputs precede its first update
    out = (t_s < outage[0]) | (t_s > outage[1] + 60)
    rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
    return f'RMS {rms(e):9.1f}″, outside the outage {rms(e[out]):7.1f}″, max {e.max() / 3600:7.3f}°'


def tracker_pass(skip_basilisk: bool) -> None:
    """Gyro + star tracker: ours (two noise models) and Basilisk's inertialUKF."""
    from reconstruct.attitude_filter import FilterSettings, run_mekf
    from reconstruct.attitude_smoother import rts_smooth
    from reconstruct.filter_measurements import QuaternionMeasurements
    from tests.independent_pass import gyro_and_tracker, star_tracker_covariance
    from tests.replay.analysis.test_defaults_survive import PASS

    d = gyro_and_tracker(PASS, outage_s=PASS.star_outage_s)
    t_s = (d['t_ns'] - d['t_ns'][0]) * 1e-9
    cov = star_tracker_covariance(PASS)
    tracker = [QuaternionMeasurements('star_tracker', d['star'], cov)]
    n = len(t_s)

    def rms_arcsec(q) -> float:
        e = (Rotation.from_quat(d['truth'][10:]) * Rotation.from_quat(q[10:]).inv()).magnitude()
        return float(np.degrees(np.sqrt(np.mean(e**2))) * 3600)

    figures = {}
    print(f'\ngyro + star tracker, {n:,} steps (bias step, 600 s outage, 180° crossing):')
    for label, settings in (
        ('ours, defaults', FilterSettings()),
        ('ours, gyro noise matched', FilterSettings(gyro_noise=3e-5, bias_walk=1e-6)),
    ):
        a = time.perf_counter()
        rec = run_mekf(d['t_ns'], d['gyro'], tracker, d['star'][0], settings=settings)
        filt_s = time.perf_counter() - a
        smooth = rts_smooth(rec)
        figures[label] = (rms_arcsec(rec.q), n / filt_s)
        print(
            f'  {label:<44} filter   {_accuracy(d["truth"], rec.q, t_s, PASS.star_outage_s)}  {n / filt_s:>9,.0f} steps/s'
        )
        print(f'  {"":<44} smoother {_accuracy(d["truth"], smooth.q, t_s, PASS.star_outage_s)}')
    if skip_basilisk:
        return
    try:
        from tests.bench.basilisk_peer import run_inertial_ukf

        best = None
        for q_sigma, q_rate in ((1e-10, 1e-9), (1e-10, 1e-7), (1e-8, 1e-7)):
            q, wall = run_inertial_ukf(
                d['t_ns'], d['gyro'], d['star'], cov, q_sigma=q_sigma, q_rate=q_rate
            )
            score = rms_arcsec(q)
            if best is None or score < best[0]:
                best = (score, q, wall, q_sigma, q_rate)
    except ImportError:
        print('  Basilisk inertialUKF: not installed (pip install bsk)')
        return
    _, q, wall, q_sigma, q_rate = best
    label = f'Basilisk inertialUKF (qNoise {q_sigma:g}, {q_rate:g})'
    print(
        f'  {label:<44} filter   {_accuracy(d["truth"], q, t_s, PASS.star_outage_s)}  {n / wall:>9,.0f} steps/s'
    )
    error, speed = figures['ours, defaults']
    print(
        f'  ours (defaults) against Basilisk, same run: RMS error {error / best[0]:.3f}×, '
        f'steps/s {speed / (n / wall):.0f}×'
    )


if __name__ == '__main__':
    main()
