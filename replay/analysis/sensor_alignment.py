"""Each vector sensor's misalignment against the body, over the pass, and the corrected pass.

``sensor_misalignments`` estimates, after the smoother, a constant rotation per vector sensor
and per pair of dihedral sensors (a two-axis sun sensor, an Earth sensor: their two angles
give the target's direction in body axes, ``sensors.dihedral_pair``)
(``reconstruct.sensor_misalignment``) from the epochs where the attitude is known five times
better than the sensor reads: against the most precise sensor, in practice the star
tracker. ``corrected`` returns the filter's inputs with each estimate taken out of its
sensor's readings (``b ← exp(−[m]×) b``; a pair's angles are those of the corrected
direction): with ``[filter] estimate_misalignment = true``
the replay filters and smooths the pass again on them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import FilterRecord, VectorMeasurements, most_precise_sensor
from reconstruct.attitude_smoother import SmoothedPass
from reconstruct.filter_measurements import DihedralPairMeasurements, pair_planes
from reconstruct.sensor_misalignment import Misalignment, estimate_misalignment
from replay.analysis.replay_types import FilterInputs
from sensors.quaternions import rotate_xyzw

#: An epoch rests on the most precise sensor within this long of one of its accepted readings.
ANCHOR_S = 2.0


def nearest_reading(t_ns: NDArray[np.int64], rows: NDArray[np.intp]) -> NDArray[np.intp]:
    """For each epoch, the nearest of the epochs ``rows`` (indices into ``t_ns``, increasing, ≥ 1)."""
    k = np.clip(np.searchsorted(t_ns[rows], t_ns), 1, max(rows.size - 1, 1))
    before, after = rows[k - 1], rows[np.minimum(k, rows.size - 1)]
    return np.where(np.abs(t_ns - t_ns[before]) <= np.abs(t_ns[after] - t_ns), before, after)


def anchored_epochs(fi: FilterInputs, record: FilterRecord) -> NDArray[np.bool_] | None:
    """The epochs within ``ANCHOR_S`` of an accepted reading of the most precise sensor."""
    best = most_precise_sensor(fi.measurements)
    if best is None:
        return None
    accepted = np.flatnonzero(record.decision[fi.measurements[best].name] == 0)
    if accepted.size == 0:
        return np.zeros(fi.t_ns.size, dtype=bool)
    near = nearest_reading(fi.t_ns, accepted)
    return np.abs(fi.t_ns - fi.t_ns[near]) <= ANCHOR_S * 1e9


def sensor_directions(m) -> tuple[NDArray[np.float64], float] | None:
    """A sensor's readings as directions in body axes, with their σ (rad); None: not a direction."""
    if isinstance(m, VectorMeasurements):
        return m.body, float(np.median(m.sigma))
    if isinstance(m, DihedralPairMeasurements):
        body = m.pair.direction_body(m.angles)
        gain = m.pair.sensitivity(m.angles)
        # the angles' σ times the direction's typical sensitivity to them (1 in the plane of
        # the other axis, larger off it)
        typical = float(np.nanmedian(gain)) if np.isfinite(gain).any() else 1.0
        return body, m.sigma * max(1.0, typical)
    return None


def sensor_misalignments(
    fi: FilterInputs, smoothed: SmoothedPass, record: FilterRecord
) -> dict[str, Misalignment]:
    """The estimate of every direction sensor that has enough anchored readings."""
    out = {}
    anchored = anchored_epochs(fi, record)
    for m in fi.measurements:
        readings = sensor_directions(m)
        if readings is None:
            continue
        body, sigma = readings
        ref = np.broadcast_to(np.asarray(m.reference, dtype=np.float64), body.shape)
        predicted = rotate_xyzw(smoothed.q, ref)
        est = estimate_misalignment(m.name, body, predicted, sigma, smoothed.p[:, :3, :3], anchored)
        if est is not None:
            out[m.name] = est
    return out


def _pair_angles(m: DihedralPairMeasurements, body: NDArray[np.float64]) -> NDArray[np.float64]:
    """The pair's two angles of directions in body axes, α = atan2(u·n₀, u·d₀), (N, 2)."""
    planes = pair_planes(m.pair)
    return np.column_stack(
        [np.arctan2(body @ planes[2 * j + 1], body @ planes[2 * j]) for j in range(2)]
    )


def corrected(fi: FilterInputs, estimates: dict[str, Misalignment]) -> FilterInputs:
    """The filter's inputs with each sensor's estimated misalignment taken out of its readings."""
    measurements = []
    for m in fi.measurements:
        est = estimates.get(m.name)
        readings = sensor_directions(m) if est is not None else None
        if readings is None:
            measurements.append(m)
            continue
        body = np.array(readings[0], dtype=np.float64)
        ok = np.all(np.isfinite(body), axis=1)
        body[ok] = Rotation.from_rotvec(-est.rotvec_rad).apply(body[ok])
        if isinstance(m, VectorMeasurements):
            measurements.append(replace(m, body=body))
            continue
        angles = np.array(m.angles, dtype=np.float64)
        angles[ok] = _pair_angles(m, body[ok])
        measurements.append(replace(m, angles=angles))
    return FilterInputs(fi.t_ns, fi.gyro, measurements)


__all__ = [
    'ANCHOR_S',
    'anchored_epochs',
    'corrected',
    'nearest_reading',
    'sensor_directions',
    'sensor_misalignments',
]
