"""Rest detection, and the gyro bias it measures.

At rest a gyro reads its bias plus noise, the best measurement of the bias there is. An epoch is
at rest when, over a ``window_s`` window around it, the rate stays within
``rate_tolerance_rad_s`` of its mean, that mean is itself below the tolerance, and the
accelerometer stays within ``acc_tolerance`` (a fraction of its median norm) of its mean.
The bias of a rest stretch is the mean rate over it; between stretches it is held from the last
one (causal) or interpolated in time between them (post-pass).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage as nd
from numpy.typing import NDArray


@dataclass(frozen=True)
class RestTest:
    """Thresholds of the rest test (defaults chosen on BROAD, see ``imu_orientation``)."""

    window_s: float = 1.5
    rate_tolerance_rad_s: float = float(np.radians(2.0))
    acc_tolerance: float = 0.05


def rest_epochs(
    rate_imu: NDArray[np.float64],
    acc_imu: NDArray[np.float64],
    rate_hz: float,
    test: RestTest | None = None,
) -> NDArray[np.bool_]:
    """The epochs at rest, (N,) bool (rates rad/s, specific force in any unit)."""
    test = test or RestTest()
    w = max(3, round(test.window_s * rate_hz))
    mean_rate = nd.uniform_filter1d(rate_imu, w, axis=0, mode='nearest')
    mean_acc = nd.uniform_filter1d(acc_imu, w, axis=0, mode='nearest')
    rate_dev = nd.maximum_filter1d(np.linalg.norm(rate_imu - mean_rate, axis=1), w)
    acc_dev = nd.maximum_filter1d(np.linalg.norm(acc_imu - mean_acc, axis=1), w)
    g = np.nanmedian(np.linalg.norm(acc_imu, axis=1))
    return (
        (rate_dev < test.rate_tolerance_rad_s)
        & (np.linalg.norm(mean_rate, axis=1) < test.rate_tolerance_rad_s)
        & (acc_dev < test.acc_tolerance * g)
    )


def rest_bias(
    rate_imu: NDArray[np.float64], rest: NDArray[np.bool_], *, post_pass: bool
) -> NDArray[np.float64] | None:
    """The bias at each epoch from the rest stretches, rad/s (N, 3); None without rest.

    Causal: within a stretch, the mean of its rates so far; after it, held. Before the first
    stretch the first stretch's first value is not known yet, so zero is used there.
    Post-pass: each stretch's mean, interpolated in time between stretches.
    """
    n = len(rate_imu)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rest.astype(np.int8), [0]])))
    if len(edges) == 0:
        return None
    starts, ends = edges[::2], edges[1::2]
    if post_pass:
        at = [(s + e - 1) / 2 for s, e in zip(starts, ends, strict=True)]
        means = np.array([rate_imu[s:e].mean(axis=0) for s, e in zip(starts, ends, strict=True)])
        k = np.arange(n)
        return np.stack([np.interp(k, at, means[:, i]) for i in range(3)], axis=1)
    bias = np.zeros((n, 3))
    held, prev = np.zeros(3), 0
    for s, e in zip(starts, ends, strict=True):
        bias[prev:s] = held
        running = np.cumsum(rate_imu[s:e], axis=0) / np.arange(1, e - s + 1)[:, None]
        bias[s:e] = running
        held, prev = running[-1], e
    bias[prev:] = held
    return bias


__all__ = ['RestTest', 'rest_bias', 'rest_epochs']
