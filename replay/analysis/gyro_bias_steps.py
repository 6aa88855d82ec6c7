"""Gyro bias steps, found against an attitude sensor and independent of the filter.

Between consecutive quaternion readings (a star tracker's ``body_from_gcrf``) the body turned
by ``rotvec(q_{k+1} ⊗ q_k⁻¹) = −ω Δt``; the gyro's mean over the same interval minus that rate
is the bias plus noise. A bias step is a change in the mean of this residual: windowed means
before and after each sample flag it when they differ by more than the threshold and by more
than six times the residual's own noise on the difference of means (measured with the
noise's covariance, estimated robustly from the series: a star tracker's rates are noisier
about its boresight), and the
epoch is the maximum-likelihood change point of the mean within a window around the flag
(the standard two-segment statistic: with a per-sample noise σ and a step δ its error is
about (σ/δ)² samples).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from replay.shared.events import intervals
from sensors.quaternions import compose_xyzw, rotvec_from_xyzw

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class BiasStep:
    """A detected step: epoch (UTC int64 ns), change (rad/s, body axes), and the statistic."""

    t_ns: int
    step_rad_s: NDArray[np.float64]
    noise_rad_s: float


def quaternion_rates(
    t_q: NDArray[np.int64], q: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Mean body rate between consecutive ``body_from_gcrf`` readings, body axes, rad/s.

    Pairs farther apart than 1.5 times the median interval (outages) are left out. Returns
    the pairs' start and end epochs and their rates (M, 3).
    """
    dt = np.diff(t_q)
    if dt.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    ok = dt <= 1.5 * np.median(dt)
    rel = rotvec_from_xyzw(compose_xyzw(q[1:], q[:-1] * _CONJ))
    w = -rel / (dt * 1e-9)[:, None]
    return t_q[:-1][ok], t_q[1:][ok], w[ok]


def rate_residuals(
    t_gyro: NDArray[np.int64],
    w_gyro: NDArray[np.float64],
    t_q: NDArray[np.int64],
    q: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Gyro mean rate minus the quaternion sensor's rate, per consecutive pair of readings.

    The gyro rate of sample j is held over [t_j, t_{j+1}). Pairs farther apart than 1.5 times
    the median interval (outages) are skipped. Returns the pairs' start epochs and (M, 3) rad/s.
    """
    a, b, w_sensor = quaternion_rates(t_q, q)
    if a.size == 0:
        return a, w_sensor
    # ∫ gyro dt by zero-order hold, via cumulative sums at the gyro epochs
    step = np.diff(t_gyro) * 1e-9
    integral = np.vstack([np.zeros(3), np.cumsum(w_gyro[:-1] * step[:, None], axis=0)])

    def at(t):
        j = np.clip(np.searchsorted(t_gyro, t, side='right') - 1, 0, t_gyro.size - 1)
        return integral[j] + w_gyro[j] * ((t - t_gyro[j]) * 1e-9)[:, None]

    inside = (a >= t_gyro[0]) & (b <= t_gyro[-1])
    a, b = a[inside], b[inside]
    w_mean = (at(b) - at(a)) / ((b - a) * 1e-9)[:, None]
    return a, w_mean - w_sensor[inside]


def robust_covariance(d: NDArray[np.float64], gain: float) -> NDArray[np.float64]:
    """The per-sample noise covariance behind differences ``d`` (M, 3) of a series, robustly.

    ``gain`` is the variance the differencing multiplies white noise by (2 for first
    differences, 6 for second ones: they also remove a slowly varying mean). Rows beyond 5
    median absolute deviations on any axis (steps, outliers) are left out.
    """
    dev = np.abs(d - np.median(d, axis=0))
    mad = np.maximum(np.median(dev, axis=0) * 1.4826, 1e-300)
    kept = d[np.all(dev <= 5.0 * mad, axis=1)]
    if len(kept) < 4:
        return np.diag(mad**2 / gain)
    return np.cov(kept.T) / gain + np.eye(3) * 1e-30


def strongest_peaks(
    flagged: NDArray[np.bool_], statistic: NDArray[np.float64], s: NDArray[np.float64],
    window_s: float,
) -> list[int]:  # fmt: skip
    """One index per run of ``flagged``: the peak of its ``statistic``.

    Runs whose peaks are closer than ``window_s`` (times ``s``, seconds) are one change
    flagged again past a dip of the statistic, and keep their stronger peak.
    """
    peaks: list[int] = []
    for a, b in intervals(flagged):
        peak = a + int(np.argmax(statistic[a : b + 1]))
        if peaks and s[peak] - s[peaks[-1]] < window_s:
            if statistic[peak] > statistic[peaks[-1]]:
                peaks[-1] = peak
            continue
        peaks.append(peak)
    return peaks


def detect_bias_steps(
    t_ns: NDArray[np.int64],
    residual: NDArray[np.float64],
    *,
    window_s: float = 60.0,
    threshold_rad_s: float = 5e-5,
) -> list[BiasStep]:
    """Steps in the mean of rate residuals (see the module docstring)."""
    m = t_ns.size
    if m < 8:
        return []
    s = (t_ns - t_ns[0]) * 1e-9
    cov = robust_covariance(np.diff(residual, axis=0), 2.0)
    info = np.linalg.inv(cov)
    sigma = float(np.sqrt(np.trace(cov) / 3.0))
    csum = np.vstack([np.zeros(3), np.cumsum(residual, axis=0)])
    lo = np.searchsorted(s, s - window_s)
    hi = np.searchsorted(s, s + window_s)
    k = np.arange(m)
    n_before, n_after = k - lo, hi - k
    full = (s - window_s >= 0.0) & (s + window_s <= s[-1])
    before = (csum[k] - csum[lo]) / np.maximum(n_before, 1)[:, None]
    after = (csum[hi] - csum[k]) / np.maximum(n_after, 1)[:, None]
    delta = after - before
    change = np.where(full, np.linalg.norm(delta, axis=1), 0.0)
    spread = 1.0 / np.maximum(n_before, 1) + 1.0 / np.maximum(n_after, 1)
    noise = sigma * np.sqrt(spread)
    # the change in its own noise's units: 6σ of the mean's difference, whatever the axis
    # (a star tracker's rates are several times noisier about its boresight)
    whitened = np.where(full, np.einsum('ni,ij,nj->n', delta, info, delta) / spread, 0.0)
    steps = []
    for peak in strongest_peaks(
        (change > threshold_rad_s) & (whitened > 36.0), whitened, s, window_s
    ):
        i0, i1 = int(lo[peak]), int(hi[peak])
        j, step = mean_change_point(residual[i0:i1], info)
        steps.append(BiasStep(int(t_ns[i0 + j]), step, float(noise[peak])))
    return steps


def mean_change_point(
    values: NDArray[np.float64], info: NDArray[np.float64] | None = None
) -> tuple[int, NDArray[np.float64]]:
    """The maximum-likelihood split of a series (n, 3) into two constant means.

    ``info`` is the inverse of the samples' noise covariance (identity by default): with a
    star tracker's rates the noisy boresight axis must not outweigh the others. Returns the
    index of the first sample after the change and the change of the mean. A constant
    offset of the whole series (a gyro bias) does not move the split.
    """
    n = values.shape[0]
    c = np.cumsum(values, axis=0)
    j = np.arange(1, n)
    left = c[:-1] / j[:, None]
    right = (c[-1] - c[:-1]) / (n - j)[:, None]
    d = left - right
    weight = np.eye(3) if info is None else info
    stat = np.einsum('ni,ij,nj->n', d, weight, d) * j * (n - j) / n
    k = int(np.argmax(stat))
    return k + 1, right[k] - left[k]


__all__ = [
    'BiasStep',
    'detect_bias_steps',
    'mean_change_point',
    'quaternion_rates',
    'rate_residuals',
    'robust_covariance',
    'strongest_peaks',
]
