"""What the sensors' misalignments add to the attitude's covariance where only they hold it.

Away from the most precise sensor (a star tracker blinded or out), the attitude rests on vector
sensors whose readings share a constant error: their misalignment m_i (estimated over the
pass, ``sensor_alignment``). The filter takes each reading's noise as independent, so it
averages the noise down while the misalignment stays: its covariance becomes confident and
wrong. The misalignment's share is a consider covariance. At one epoch the attitude that best
explains unit readings b_i = exp([m_i]×) u_i, with information J = Σ A_i,
A_i = (I − u_i u_iᵀ) r_i/σ_i² (r_i readings per second), is off by δθ = J⁺ Σ A_i m_i (the
rotation about a lone direction, which the readings do not see, is left to the gyro: J is
pseudo-inverted). How the filter blends the sensors over time (through the gyro, from
epochs of another geometry) moves that error within each sensor's plane, so each
misalignment is spread over every direction of it, with the size of its part that moves the
direction and of its estimate's uncertainty there, s_i = |P_i m_i|² + tr(P_i C_i P_i),
P_i = I − u_i u_iᵀ (only the second term once taken out of the readings, or when no axis of
m_i is beyond ``SIGNIFICANT`` σ: an aligned sensor's estimate is noise of that size):

    C_sys = J⁺ (Σ_i A_i A_iᵀ s_i) J⁺,

added to the smoothed attitude covariance at the epochs not anchored on the precise sensor
where the sensor holds the attitude (within ``HOLD_S`` of one of its readings). On the
simulated pass of ``tests/replay/analysis/test_sensor_alignment.py`` (Sun sensor 0.4°,
magnetometer 0.58° off, the tracker away for 1,100 s) it takes the smoothed error from
64 % to 99.9 % inside its 3σ ellipsoid; the form m mᵀ + C, which keeps each misalignment's
direction, gives 96 %: the single-epoch direction is not the filter's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from reconstruct.attitude_filter import FilterRecord
from reconstruct.attitude_smoother import SmoothedPass
from reconstruct.sensor_misalignment import Misalignment
from replay.analysis.replay_types import FilterInputs
from replay.analysis.sensor_alignment import anchored_epochs, nearest_reading, sensor_directions
from sensors.quaternions import rotate_xyzw

#: a sensor holds the attitude up to this long from one of its readings
HOLD_S = 10.0
#: a misalignment beyond this many σ on an axis is one the data show; below, only its
#: estimate's uncertainty is added (an aligned sensor's estimate is noise of that size)
SIGNIFICANT = 3.0


def misalignment_covariance(
    fi: FilterInputs,
    smoothed: SmoothedPass,
    record: FilterRecord,
    estimates: dict[str, Misalignment],
    *,
    applied: bool,
) -> NDArray[np.float64] | None:
    """C_sys per epoch, body axes, rad² (N, 3, 3); None when nothing is to be added.

    Args:
        fi: The filter's inputs (the readings as the filter took them).
        smoothed: The smoothed pass (its attitude gives each direction u_i).
        record: The forward record (which readings were accepted, which epochs anchored).
        estimates: The misalignment of each sensor that has one.
        applied: Whether the readings had their misalignment taken out.
    """
    anchored = anchored_epochs(fi, record)
    if anchored is None or anchored.all() or not estimates:
        return None
    n = fi.t_ns.size
    free = ~anchored
    info = np.zeros((n, 3, 3))
    spread = np.zeros((n, 3, 3))
    for m in fi.measurements:
        est = estimates.get(m.name)
        readings = sensor_directions(m)
        if est is None or readings is None:
            continue
        share = _share(m.name, readings, m.reference, fi, smoothed, record, free)
        if share is None:
            continue
        at, u, a = share
        # only the part that moves the direction counts (a turn about u leaves it): the
        # estimate's uncertainty there, tr(C) − uᵀCu, and, left in the readings and shown
        # by the data, the misalignment itself, |m|² − (u·m)²
        size = np.trace(est.covariance) - np.einsum('ni,ij,nj->n', u, est.covariance, u)
        m = est.rotvec_rad
        if not applied and np.any(np.abs(m) > SIGNIFICANT * est.sigma_rad):
            size = size + m @ m - (u @ m) ** 2
        info[at] += a
        spread[at] += a @ a * size[:, None, None]
    have = np.abs(info).sum(axis=(1, 2)) > 0
    if not have.any():
        return None
    out = np.zeros((n, 3, 3))
    # a lone direction leaves one axis unseen: its eigenvalue is rounding, not information
    inv = np.linalg.pinv(info[have], rcond=1e-6, hermitian=True)
    out[have] = inv @ spread[have] @ inv
    return out


def _share(name, readings, reference, fi, smoothed, record, free):
    """Where a sensor holds the attitude, and its information there per second.

    The epochs: free ones within ``HOLD_S`` of one of its accepted readings, whose reference
    direction they take; the information: (I − u uᵀ) × its reading rate / σ².
    """
    body, sigma = readings
    accepted = np.flatnonzero((record.decision[name] == 0) & np.all(np.isfinite(body), axis=1))
    if accepted.size < 2:
        return None
    t = fi.t_ns
    rate = (accepted.size - 1) / ((t[accepted[-1]] - t[accepted[0]]) * 1e-9)
    near = nearest_reading(t, accepted)
    at = free & (np.abs(t - t[near]) <= HOLD_S * 1e9)
    if not at.any():
        return None
    ref = np.broadcast_to(np.asarray(reference, dtype=np.float64), body.shape)
    u = rotate_xyzw(smoothed.q[at], ref[near[at]])
    return at, u, (np.eye(3) - np.einsum('ni,nj->nij', u, u)) * (rate / sigma**2)


__all__ = ['HOLD_S', 'SIGNIFICANT', 'misalignment_covariance']
