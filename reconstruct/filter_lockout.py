"""The filter's lock-out test: its most precise sensor, and when the gate has kept it out.

``attitude_filter`` recovers from a lock-out the way it re-initializes (see its module);
this module says which sensor counts (the quaternion sensor of smallest covariance) and
where its readings have all been rejected for too long.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from reconstruct.filter_measurements import Measurement, QuaternionMeasurements

#: A lock-out needs at least this many rejected readings in a row (one outlier is not one).
LOCKOUT_READINGS = 5
#: A reading's decision codes (``FilterRecord.decision``; ``attitude_filter`` has the rest).
REASON_ACCEPTED = 0
REASON_GATED = 1


def most_precise_sensor(measurements: list[Measurement]) -> int | None:
    """The index of the quaternion sensor of smallest covariance trace (None without one)."""
    best = None
    for i, m in enumerate(measurements):
        if isinstance(m, QuaternionMeasurements):
            trace = float(np.trace(np.atleast_3d(m.covariance).reshape(-1, 3, 3)[0]))
            if best is None or trace < best[0]:
                best = (trace, i)
    return None if best is None else best[1]


def first_lockout(
    decision: NDArray[np.int8], t_ns: NDArray[np.int64], start: int, lockout_ns: int
) -> tuple[int, int] | None:
    """The first lock-out of a sensor at or after ``start``: (k, j), or None.

    Epoch k is where its readings have all been rejected for more than ``lockout_ns`` since
    its last accepted one (epoch j), at least ``LOCKOUT_READINGS`` of them.
    """
    accepted = np.flatnonzero(decision == REASON_ACCEPTED)
    rejected = np.flatnonzero(decision == REASON_GATED)
    candidates = rejected[rejected >= start]
    if candidates.size == 0:
        return None
    pos = np.searchsorted(accepted, candidates) - 1
    last = np.where(pos >= 0, accepted[np.maximum(pos, 0)], 0)
    count = np.searchsorted(rejected, candidates, 'right') - np.searchsorted(
        rejected, last, 'right'
    )
    hit = np.flatnonzero((t_ns[candidates] - t_ns[last] > lockout_ns) & (count >= LOCKOUT_READINGS))
    if hit.size == 0:
        return None
    return int(candidates[hit[0]]), int(last[hit[0]])


__all__ = [
    'LOCKOUT_READINGS',
    'REASON_ACCEPTED',
    'REASON_GATED',
    'first_lockout',
    'most_precise_sensor',
]
