"""Is the magnetometer seeing the Earth's field? Its norm and dip against running references.

Near iron, a motor or a magnet the measured field changes its norm, or its angle to gravity
(the dip), or both; a heading taken from it is then wrong by tens of degrees. Each reading's
norm and dip (against the accelerometer's gravity direction) are compared with references
learned from the readings accepted so far:

- a reading is disturbed when its norm departs from the reference by more than
  ``norm_tolerance`` (a fraction) or its dip by more than ``dip_tolerance_rad``;
- after a disturbance, readings are accepted again only once they have agreed for
  ``settle_s`` (a disturbance seldom ends cleanly);
- the references follow slow changes (time constant ``reference_tau_s``) through accepted
  readings, and a lasting change (a new room, a new steady field) is adopted once a new norm
  and dip have held for ``relearn_s`` while the sensor turned by ``relearn_turn_rad``: a
  magnet attached to the sensor turns with it, so its norm and dip do not hold while it turns.

Post-pass, the same test runs backward too and a reading must pass both ways.
(After the magnetic disturbance rejection of Laidig and Seel's VQF, 2023.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from reconstruct.quasi_inertial import lowpass


@dataclass(frozen=True)
class MagneticTest:
    """Thresholds of the disturbance test (defaults chosen on BROAD, see ``imu_orientation``)."""

    norm_tolerance: float = 0.1
    dip_tolerance_rad: float = float(np.radians(10.0))
    settle_s: float = 0.5
    reference_tau_s: float = 20.0
    relearn_s: float = 20.0
    relearn_turn_rad: float = float(np.radians(20.0))
    #: a short low-pass of the norm and dip before the test (noise, not disturbance)
    current_tau_s: float = 0.05


def field_norm_and_dip(
    mag_imu: NDArray[np.float64], up_imu: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The field's norm (its unit) and its elevation above the horizontal, rad (the dip, < 0 where it points down)."""
    norm = np.linalg.norm(mag_imu, axis=1)
    up = up_imu / np.linalg.norm(up_imu, axis=1, keepdims=True)
    with np.errstate(invalid='ignore', divide='ignore'):
        sin_dip = np.sum(mag_imu * up, axis=1) / norm
    return norm, np.arcsin(np.clip(sin_dip, -1.0, 1.0))


def _one_way(norm, dip, turn_rate, dt: float, test: MagneticTest) -> NDArray[np.bool_]:
    """Disturbed readings, forward in time (a plain loop: 1 µs a reading)."""
    n = len(norm)
    disturbed = np.zeros(n, dtype=np.bool_)
    head = max(1, min(n, round(1.0 / dt)))
    ref_norm, ref_dip = float(np.median(norm[:head])), float(np.median(dip[:head]))
    agreed = test.settle_s
    cand_norm, cand_dip, cand_time, cand_turn = ref_norm, ref_dip, 0.0, 0.0
    a_ref, a_cand = dt / test.reference_tau_s, dt / 1.0
    for k, (nk, dk, wk) in enumerate(
        zip(norm.tolist(), dip.tolist(), turn_rate.tolist(), strict=True)
    ):
        ok = (
            abs(nk / ref_norm - 1) < test.norm_tolerance
            and abs(dk - ref_dip) < test.dip_tolerance_rad
        )
        agreed = agreed + dt if ok else 0.0
        if ok and agreed >= test.settle_s:
            ref_norm += a_ref * (nk - ref_norm)
            ref_dip += a_ref * (dk - ref_dip)
            cand_time = cand_turn = 0.0
            continue
        disturbed[k] = True
        steady = (
            abs(nk / cand_norm - 1) < test.norm_tolerance / 2
            and abs(dk - cand_dip) < test.dip_tolerance_rad / 2
        )
        if steady:
            cand_time += dt
            cand_turn += wk * dt
            cand_norm += a_cand * (nk - cand_norm)
            cand_dip += a_cand * (dk - cand_dip)
        else:
            cand_norm, cand_dip, cand_time, cand_turn = nk, dk, 0.0, 0.0
        if cand_time > test.relearn_s and cand_turn > test.relearn_turn_rad:
            ref_norm, ref_dip, agreed = cand_norm, cand_dip, test.settle_s
    return disturbed


def magnetic_disturbance(
    norm: NDArray[np.float64],
    dip: NDArray[np.float64],
    turn_rate: NDArray[np.float64],
    rate_hz: float,
    *,
    post_pass: bool,
    test: MagneticTest | None = None,
) -> NDArray[np.bool_]:
    """The readings not to use, (N,) bool.

    Args:
        norm: The field's norm per reading (any unit; NaN: no reading).
        dip: Its dip, rad (``field_norm_and_dip``).
        turn_rate: The gyro's rate norm, rad/s (how much the sensor turned: a new field is
            adopted only if it held while the sensor turned).
        rate_hz: Sampling rate.
        post_pass: Also test backward in time (the future used).
        test: Thresholds.
    """
    test = test or MagneticTest()
    have = np.isfinite(norm) & np.isfinite(dip)
    out = ~have
    if have.sum() < 2:
        return out
    idx = np.flatnonzero(have)
    dt = 1.0 / rate_hz
    n_f = lowpass(norm[idx], rate_hz, test.current_tau_s, zero_phase=post_pass, order=1)
    d_f = lowpass(dip[idx], rate_hz, test.current_tau_s, zero_phase=post_pass, order=1)
    w = np.nan_to_num(np.asarray(turn_rate, float)[idx])
    bad = _one_way(n_f, d_f, w, dt, test)
    if post_pass:
        bad |= _one_way(n_f[::-1], d_f[::-1], w[::-1], dt, test)[::-1]
    out[idx] = bad
    return out


__all__ = ['MagneticTest', 'field_norm_and_dip', 'magnetic_disturbance']
