"""Orientation of an IMU (gyro, accelerometer, optional magnetometer) in ENU, magnetic north.

``estimate_orientation`` runs the replay's MEKF (``attitude_filter.run_mekf``) and, post-pass,
its RTS smoother, on measurements prepared so that disturbances do not reach them:

1. **Gyro sampling**: a sample is the mean rate over the interval that ends at its epoch
   (``gyro_sample = 'interval_end'``, as most IMUs and VQF take it); the filter applies rates
   over [t_k, t_k+1), so the samples are moved one epoch earlier. ``'interval_start'`` and
   ``'instant'`` (the rate at the epoch: the mean of two neighbours) can be declared.
2. **Rest**: rest stretches (``gyro_rest``) measure the gyro bias; it is taken out before the
   filter, which then estimates what remains, with the gyro's scale factors and axis
   misalignments (a 0.1 % scale error is 10° of heading after 10,000° of turning).
3. **Gravity**: the accelerometer low-passed in the gyro's strapdown frame
   (``quasi_inertial.gravity_direction``, τ = ``acc_tau_s``), so translation, tapping and
   vibration average out while gravity does not lag the rotation.
4. **Magnetometer**: its lag behind the gyro measured on the data (``sensor_lag``) and taken
   out; readings whose norm or dip depart from their running references rejected
   (``magnetic_disturbance``); the rest correct the heading only (they cannot tilt the
   estimate). North's dip is that of the first seconds' accepted readings.

Defaults (the noise model and thresholds below) were chosen on BROAD trials 02, 05, 10, 24,
30 and 35 and are the same for every trial (``tests/bench/bench_broad.py`` scores all 12).
``mag=None`` gives the 6D estimate: heading from the gyro alone, starting at zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from reconstruct.attitude_filter import FilterRecord, FilterSettings, VectorMeasurements, run_mekf
from reconstruct.gyro_rest import RestTest, rest_bias, rest_epochs
from reconstruct.gyro_sampling import gyro_over_steps
from reconstruct.magnetic_disturbance import MagneticTest, field_norm_and_dip, magnetic_disturbance
from reconstruct.quasi_inertial import gravity_direction
from reconstruct.sensor_lag import reading_lag, shifted_readings
from reconstruct.wahba import triad

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
_UP = np.array([0.0, 0.0, 1.0])


def _default_filter() -> FilterSettings:
    return FilterSettings(
        gyro_noise=3e-4,
        bias_walk=1e-5,
        initial_attitude_sigma=0.05,
        initial_bias_sigma=0.01,
        scale_factor=True,
        misalignment=True,
        lockout_s=None,
    )


@dataclass(frozen=True)
class OrientationSettings:
    """How ``estimate_orientation`` treats its inputs.

    Attributes:
        gyro_sample: What a gyro sample is (``reconstruct.gyro_sampling``): ``interval_end``
            (the mean rate over the interval ending at its epoch), ``interval_start`` or
            ``instant``.
        acc_tau_s: The accelerometer's low-pass time constant in the strapdown frame, s.
        acc_sigma: 1σ of the low-passed gravity direction, per sample (rad).
        mag_sigma: 1σ of the magnetometer's direction, per sample (rad), heading only.
        mag_max_lag_s: The magnetometer lags tried against the gyro, ± s (0: none).
        north_s: Seconds of accepted magnetometer readings that set north's dip.
        filter: The MEKF's noise model.
        magnetic: The magnetic disturbance test.
        rest: The rest test.
    """

    gyro_sample: str = 'interval_end'
    acc_tau_s: float = 1.5
    acc_sigma: float = 0.05
    mag_sigma: float = 0.2
    mag_max_lag_s: float = 0.05
    north_s: float = 5.0
    filter: FilterSettings = field(default_factory=_default_filter)
    magnetic: MagneticTest = field(default_factory=MagneticTest)
    rest: RestTest = field(default_factory=RestTest)


@dataclass(frozen=True)
class OrientationRun:
    """What ``orientation_run`` found besides the orientation.

    Attributes:
        enu_from_imu: Orientation, scalar last (N, 4).
        record: The forward filter's record (``body_from_ref`` there is ``imu_from_enu``).
        rest: Epochs at rest, (N,).
        mag_disturbed: Magnetometer readings rejected as disturbed, (N,) (all False in 6D).
        mag_lag_samples: The magnetometer's measured lag behind the gyro, samples.
        dip_rad: North's dip used as the magnetic reference, rad.
    """

    enu_from_imu: NDArray[np.float64]
    record: FilterRecord
    rest: NDArray[np.bool_]
    mag_disturbed: NDArray[np.bool_]
    mag_lag_samples: int
    dip_rad: float


def _checked(name: str, x, n: int | None) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f'({n}, 3)' if n is not None else '(N, 3)'
        msg = f'estimate_orientation: expected {name} of shape {want}, found {a.shape}'
        raise ValueError(msg)
    return a


def _north(mag_unit, up_unit, usable, first: int) -> tuple[NDArray[np.float64], float]:
    """Magnetic north in ENU (unit) and its dip, from the first accepted readings."""
    head = np.flatnonzero(usable)[:first]
    if len(head) == 0:
        head = np.arange(min(first, len(mag_unit)))
    dip = float(np.median(np.arcsin(np.clip(np.sum(mag_unit[head] * up_unit[head], 1), -1, 1))))
    return np.array([0.0, np.cos(dip), np.sin(dip)]), dip


def _initial(up_unit, mag_unit, north, usable) -> NDArray[np.float64]:
    """``imu_from_enu`` at the first epoch: TRIAD on gravity and the field, or gravity alone."""
    if mag_unit is not None and usable[0] and abs(float(up_unit[0] @ mag_unit[0])) < 0.99:
        return triad(up_unit[:1], mag_unit[:1], _UP[None], north[None]).as_quat().reshape(4)
    # the smallest rotation taking ENU's up to the measured up: heading zero
    axis = np.cross(_UP, up_unit[0])
    s, c = np.linalg.norm(axis), float(_UP @ up_unit[0])
    if s < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0]) if c > 0 else np.array([1.0, 0.0, 0.0, 0.0])
    half = 0.5 * np.arctan2(s, c)
    # imu_from_enu maps ENU's up onto the up measured in IMU axes
    return np.concatenate([axis / s * np.sin(half), [np.cos(half)]])


def orientation_run(
    gyr: NDArray[np.float64],
    acc: NDArray[np.float64],
    mag: NDArray[np.float64] | None,
    rate_hz: float,
    *,
    smooth: bool = False,
    settings: OrientationSettings | None = None,
) -> OrientationRun:
    """``estimate_orientation`` with what it found on the way (see the module)."""
    s = settings or OrientationSettings()
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        msg = f'estimate_orientation: expected a positive sampling rate, found {rate_hz!r}'
        raise ValueError(msg)
    gyr = _checked('gyr (rad/s)', gyr, None)
    n = len(gyr)
    acc = _checked('acc', acc, n)
    if n < 2:
        msg = f'estimate_orientation: expected at least 2 samples, found {n}'
        raise ValueError(msg)
    rate = gyro_over_steps(gyr, s.gyro_sample)
    rest = rest_epochs(rate, acc, rate_hz, s.rest)
    bias = rest_bias(rate, rest, post_pass=smooth)
    if bias is not None:
        rate = rate - bias
    up = gravity_direction(rate, acc, rate_hz, s.acc_tau_s, zero_phase=smooth)
    up_unit = up / np.linalg.norm(up, axis=1, keepdims=True)
    t_ns = np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    measurements = [VectorMeasurements('accelerometer', _UP, up, s.acc_sigma)]
    disturbed, lag, north, dip, mag_unit = np.zeros(n, bool), 0, None, float('nan'), None
    if mag is not None:
        mag = _checked('mag', mag, n)
        norm, elevation = field_norm_and_dip(mag, up_unit)
        turn = np.linalg.norm(gyr, axis=1)
        disturbed = magnetic_disturbance(
            norm, elevation, turn, rate_hz, post_pass=smooth, test=s.magnetic
        )
        if s.mag_max_lag_s > 0:
            lag = reading_lag(rate, mag, rate_hz, usable=~disturbed, max_lag_s=s.mag_max_lag_s)
        mag = shifted_readings(mag, lag)
        disturbed = shifted_readings(disturbed[:, None], lag)[:, 0]
        mag_unit = mag / np.linalg.norm(mag, axis=1, keepdims=True)
        north, dip = _north(mag_unit, up_unit, ~disturbed, round(s.north_s * rate_hz))
        measurements.append(
            VectorMeasurements(
                'magnetometer', north, mag, s.mag_sigma, heading_only=True, disturbed=disturbed
            )
        )
    q0 = _initial(up_unit, mag_unit, north, ~disturbed)
    record = run_mekf(t_ns, rate, measurements, q0, settings=s.filter)
    imu_from_enu = record.q
    if smooth:
        from reconstruct.attitude_smoother import rts_smooth

        imu_from_enu = rts_smooth(record).q
    return OrientationRun(imu_from_enu * _CONJ, record, rest, disturbed, lag, dip)


def estimate_orientation(
    gyr: NDArray[np.float64],
    acc: NDArray[np.float64],
    mag: NDArray[np.float64] | None,
    rate_hz: float,
    *,
    smooth: bool = False,
    settings: OrientationSettings | None = None,
) -> NDArray[np.float64]:
    """``enu_from_imu`` quaternions, scalar last (N, 4), in ENU with magnetic north.

    Args:
        gyr: Angular rates in IMU axes, rad/s (N, 3), sampled at ``rate_hz``.
        acc: Specific force in IMU axes (N, 3), any unit (at rest it points up).
        mag: Magnetic field in IMU axes (N, 3), any unit, or None (6D: heading from the gyro
            alone, zero at the start).
        rate_hz: The common sampling rate, Hz.
        smooth: Post-pass: the RTS smoother over the forward filter, and zero-phase
            low-passes (the future used). Otherwise every estimate uses only the past.
        settings: Defaults as stated in the module.
    """
    return orientation_run(gyr, acc, mag, rate_hz, smooth=smooth, settings=settings).enu_from_imu


__all__ = ['OrientationRun', 'OrientationSettings', 'estimate_orientation', 'orientation_run']
