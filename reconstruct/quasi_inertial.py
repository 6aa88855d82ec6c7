"""Gravity seen through a quasi-inertial frame: the accelerometer low-passed where gravity stands still.

An accelerometer measures gravity plus every other acceleration (translation, vibration, the
centripetal term of a rotation). Low-passing it in the sensor frame delays gravity whenever the
sensor turns; low-passing it in a frame that does not turn keeps gravity (constant there) and
averages the others out, since a translation's acceleration integrates to a bounded velocity.
The frame is the gyro's strapdown integration, ``q_i_from_imu``: it drifts with the gyro's
bias, but only the rotation between two epochs a few filter time constants apart matters, and
that is a bias of 0.5°/s times the time constant at worst (the idea of Laidig and Seel's VQF,
2023, built here on our own filter).

``strapdown`` has a numpy reference (``strapdown_numpy``) and a compiled loop.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sg
from numba import njit
from numpy.typing import NDArray

from sensors.quaternions import compose_xyzw, rotate_xyzw, xyzw_from_rotvec

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def strapdown_numpy(rate_imu: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """``i_from_imu`` of each epoch, scalar last (N, 4), from rates over [t_k, t_k+1), rad/s."""
    steps = xyzw_from_rotvec(np.asarray(rate_imu, float)[:-1] * dt)
    out = np.empty((len(rate_imu), 4))
    out[0] = (0.0, 0.0, 0.0, 1.0)
    for k, step in enumerate(steps, start=1):
        q = compose_xyzw(out[k - 1][None], step[None])[0]
        out[k] = q / np.linalg.norm(q)
    return out


@njit(cache=True)
def _strapdown(rate_imu, dt):
    n = rate_imu.shape[0]
    out = np.empty((n, 4))
    x, y, z, w = 0.0, 0.0, 0.0, 1.0
    out[0] = (x, y, z, w)
    for k in range(1, n):
        r = rate_imu[k - 1] * dt
        angle = np.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
        s = 0.5 - angle * angle / 48.0 if angle < 1e-6 else np.sin(0.5 * angle) / angle
        bx, by, bz, bw = r[0] * s, r[1] * s, r[2] * s, np.cos(0.5 * angle)
        # i_from_imu(k) = i_from_imu(k − 1) ⊗ step (the step in the sensor's axes)
        x, y, z, w = (
            w * bx + bw * x + y * bz - z * by,
            w * by + bw * y + z * bx - x * bz,
            w * bz + bw * z + x * by - y * bx,
            w * bw - x * bx - y * by - z * bz,
        )
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        out[k] = (x, y, z, w)
    return out


def strapdown(rate_imu: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """``i_from_imu``, scalar last (N, 4): the rates (rad/s, each over [t_k, t_k+1)) integrated."""
    return _strapdown(np.ascontiguousarray(rate_imu, dtype=np.float64), float(dt))


def lowpass(
    x: NDArray[np.float64], rate_hz: float, tau_s: float, *, zero_phase: bool, order: int = 2
) -> NDArray[np.float64]:
    """A Butterworth low-pass along axis 0 with time constant ``tau_s``.

    Causal (``lfilter``, started at the first value so that it does not ring) or zero-phase
    (``filtfilt``, for post-pass use). The cut-off is √2 / (2π τ) for order 2 (a step settles
    as a first-order filter of τ would), 1 / (2π τ) for order 1.
    """
    cutoff = (np.sqrt(2.0) if order == 2 else 1.0) / (2 * np.pi * tau_s)
    b, a = sg.butter(order, min(cutoff, 0.45 * rate_hz), fs=rate_hz)
    x = np.asarray(x, float)
    if zero_phase:
        pad = min(len(x) - 1, int(3 * tau_s * rate_hz))
        return sg.filtfilt(b, a, x, axis=0, padlen=max(pad, 0))
    zi = sg.lfilter_zi(b, a)
    zi = zi.reshape((-1,) + (1,) * (x.ndim - 1)) * x[:1]
    return sg.lfilter(b, a, x, axis=0, zi=zi)[0]


def gravity_direction(
    rate_imu: NDArray[np.float64],
    acc_imu: NDArray[np.float64],
    rate_hz: float,
    tau_s: float,
    *,
    zero_phase: bool,
) -> NDArray[np.float64]:
    """The accelerometer low-passed in the strapdown frame, back in sensor axes (N, 3).

    Args:
        rate_imu: Bias-corrected rates, rad/s (N, 3), each over [t_k, t_k+1).
        acc_imu: Specific force in sensor axes (N, 3), any unit (gravity reads "up").
        rate_hz: Sampling rate.
        tau_s: Low-pass time constant: longer averages out slower motion, and lets the
            strapdown's drift in.
        zero_phase: Post-pass (the future used) or causal.

    Returns:
        The low-passed specific force in sensor axes, the unit of ``acc_imu``.
    """
    i_from_imu = strapdown(rate_imu, 1.0 / rate_hz)
    acc_i = rotate_xyzw(i_from_imu, np.asarray(acc_imu, float))
    smooth_i = lowpass(acc_i, rate_hz, tau_s, zero_phase=zero_phase)
    return rotate_xyzw(i_from_imu * _CONJ, smooth_i)


__all__ = ['gravity_direction', 'lowpass', 'strapdown', 'strapdown_numpy']
