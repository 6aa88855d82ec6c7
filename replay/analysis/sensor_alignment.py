"""Each vector sensor's misalignment against the body, over the pass, and the corrected pass.

``sensor_misalignments`` estimates, after the smoother, a constant rotation per vector sensor
(``reconstruct.sensor_misalignment``) from the epochs where the attitude is known five times
better than the sensor reads: against the most precise sensor, in practice the star
tracker. ``corrected`` returns the filter's inputs with each estimate taken out of its
sensor's readings (``b ← exp(−[m]×) b``): with ``[filter] estimate_misalignment = true``
the replay filters and smooths the pass again on them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import FilterRecord, VectorMeasurements, most_precise_sensor
from reconstruct.attitude_smoother import SmoothedPass
from reconstruct.sensor_misalignment import Misalignment, estimate_misalignment
from replay.analysis.replay_types import FilterInputs
from sensors.quaternions import rotate_xyzw

#: An epoch rests on the most precise sensor within this long of one of its accepted readings.
ANCHOR_S = 2.0


def anchored_epochs(fi: FilterInputs, record: FilterRecord) -> NDArray[np.bool_] | None:
    """The epochs within ``ANCHOR_S`` of an accepted reading of the most precise sensor."""
    best = most_precise_sensor(fi.measurements)
    if best is None:
        return None
    name = fi.measurements[best].name
    accepted = fi.t_ns[record.decision[name] == 0]
    if accepted.size == 0:
        return np.zeros(fi.t_ns.size, dtype=bool)
    k = np.clip(np.searchsorted(accepted, fi.t_ns), 1, max(accepted.size - 1, 1))
    near = np.minimum(
        np.abs(fi.t_ns - accepted[k - 1]),
        np.abs(fi.t_ns - accepted[np.minimum(k, accepted.size - 1)]),
    )
    return near <= ANCHOR_S * 1e9


def sensor_misalignments(
    fi: FilterInputs, smoothed: SmoothedPass, record: FilterRecord
) -> dict[str, Misalignment]:
    """The estimate of every vector sensor that has enough anchored readings."""
    out = {}
    anchored = anchored_epochs(fi, record)
    for m in fi.measurements:
        if not isinstance(m, VectorMeasurements):
            continue
        ref = np.broadcast_to(np.asarray(m.reference, dtype=np.float64), m.body.shape)
        predicted = rotate_xyzw(smoothed.q, ref)
        est = estimate_misalignment(
            m.name, m.body, predicted, m.sigma, smoothed.p[:, :3, :3], anchored
        )
        if est is not None:
            out[m.name] = est
    return out


def corrected(fi: FilterInputs, estimates: dict[str, Misalignment]) -> FilterInputs:
    """The filter's inputs with each sensor's estimated misalignment taken out of its readings."""
    measurements = []
    for m in fi.measurements:
        est = estimates.get(m.name)
        if est is None or not isinstance(m, VectorMeasurements):
            measurements.append(m)
            continue
        body = np.array(m.body, dtype=np.float64)
        ok = np.all(np.isfinite(body), axis=1)
        body[ok] = Rotation.from_rotvec(-est.rotvec_rad).apply(body[ok])
        measurements.append(replace(m, body=body))
    return FilterInputs(fi.t_ns, fi.gyro, measurements)


__all__ = ['ANCHOR_S', 'anchored_epochs', 'corrected', 'sensor_misalignments']
