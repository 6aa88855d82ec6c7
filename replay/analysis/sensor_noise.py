"""Sensor noise estimated from a pass itself, for a drafted mission file.

- The gyro: white rate noise from the second differences of its readings (the motion's own
  second difference at 10 Hz is orders of magnitude below any gyro's noise), as an angle
  random walk σ_g = σ_ω √Δt.
- A quaternion sensor: its error ε (body axes) against the gyro-propagated attitude, whose
  slow drift (the gyro's bias) the second differences remove: cov(Δ²ε) = 6 Σ + 2 σ_g² Δt I.
  An axis with a noise twice the others' is a star tracker's boresight (its roll is worse).
- A vector sensor: the angle between its reading and its reference (Sun, field, nadir)
  turned into body axes by the attitude, a Rayleigh variable whose median is 1.1774 σ and
  95th percentile 2.4477 σ; the larger of the two σ is kept, so a reference model's
  systematic error (a heavier tail than noise) is not underweighted. This σ holds the
  sensor's noise and the model's error alike, which is what a filter weighting the reading
  needs.

Robust throughout (medians and MAD, rows beyond five scales dropped), so a few outliers of a
damaged stream do not set the noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.attitude_conventions import gyro_attitude

MAD_TO_SIGMA = 1.4826
RAYLEIGH_MEDIAN = np.sqrt(2 * np.log(2))  # median of a Rayleigh variable over its σ
RAYLEIGH_P95 = np.sqrt(-2 * np.log(0.05))  # its 95th percentile over its σ


def _regular(t_ns: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Second differences whose two intervals are both within 10 % of the median spacing."""
    d = np.diff(t_ns).astype(np.float64)
    med = np.median(d)
    ok = np.abs(d - med) <= 0.1 * med
    return ok[:-1] & ok[1:]


def gyro_noise(t_ns: NDArray[np.int64], w: NDArray[np.float64]) -> tuple[float, float]:
    """(σ_g rad/√s, σ_ω rad/s) of a gyro from its second differences (MAD per axis, mean)."""
    d2 = w[2:] - 2 * w[1:-1] + w[:-2]
    d2 = d2[_regular(t_ns) & np.all(np.isfinite(d2), axis=1)]
    dev = np.abs(d2 - np.median(d2, axis=0))
    sigma_w = float(np.mean(MAD_TO_SIGMA * np.median(dev, axis=0) / np.sqrt(6.0)))
    dt = float(np.median(np.diff(t_ns))) * 1e-9
    return sigma_w * np.sqrt(dt), sigma_w


@dataclass(frozen=True)
class QuaternionNoise:
    """A quaternion sensor's noise, body axes.

    Attributes:
        sigma: 1σ across the boresight (or on every axis), rad.
        roll_sigma: 1σ about the boresight, rad (None when no axis stands out).
        boresight: The axis of the largest noise, body axes (None likewise).
        samples: The second differences it rests on.
    """

    sigma: float
    roll_sigma: float | None
    boresight: tuple[float, float, float] | None
    samples: int


def quaternion_noise(
    t_gyro: NDArray[np.int64],
    w_gyro: NDArray[np.float64],
    t_q: NDArray[np.int64],
    body_from_gcrf: NDArray[np.float64],
    gyro_sigma_rad_sqrt_s: float,
) -> QuaternionNoise | None:
    """The module's estimate for readings ``body_from_gcrf`` (x, y, z, w) at ``t_q``."""
    inside = (t_q >= t_gyro[0]) & (t_q <= t_gyro[-1]) & np.all(np.isfinite(body_from_gcrf), axis=1)
    t, q = t_q[inside], body_from_gcrf[inside]
    if t.size < 20:
        return None
    g = gyro_attitude(t_gyro, w_gyro, t)  # G(t) · A(t0) = A(t)
    a0 = (g.inv() * Rotation.from_quat(q))[: min(20, t.size)].mean()
    eps = (Rotation.from_quat(q) * (g * a0).inv()).as_rotvec()
    d2 = eps[2:] - 2 * eps[1:-1] + eps[:-2]
    d2 = d2[_regular(t)]
    scale = MAD_TO_SIGMA * np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    d2 = d2[np.all(np.abs(d2) <= 5 * np.maximum(scale, 1e-12), axis=1)]
    if d2.shape[0] < 10:
        return None
    dt = float(np.median(np.diff(t))) * 1e-9
    cov = (d2.T @ d2 / d2.shape[0] - 2 * gyro_sigma_rad_sqrt_s**2 * dt * np.eye(3)) / 6.0
    values, vectors = np.linalg.eigh(cov)
    values = np.maximum(values, (1e-7) ** 2)  # a noise floor of 0.02″: never a zero σ
    across = float(np.sqrt(np.mean(values[:2])))
    if values[2] > 4 * np.mean(values[:2]):
        axis = vectors[:, 2] * np.sign(vectors[np.argmax(np.abs(vectors[:, 2])), 2])
        bore = tuple(float(x) for x in axis / np.linalg.norm(axis))
        return QuaternionNoise(across, float(np.sqrt(values[2])), bore, int(d2.shape[0]))  # type: ignore[arg-type]
    return QuaternionNoise(float(np.sqrt(np.mean(values))), None, None, int(d2.shape[0]))


def direction_noise(
    body_unit: NDArray[np.float64], seen_unit: NDArray[np.float64]
) -> tuple[float, float] | None:
    """(σ rad, median angle rad) of measured directions against the expected ones (N, 3)."""
    ok = np.all(np.isfinite(body_unit), axis=1) & np.all(np.isfinite(seen_unit), axis=1)
    if ok.sum() < 10:
        return None
    cos = np.einsum('ij,ij->i', body_unit[ok], seen_unit[ok])
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    med = float(np.median(angle))
    return max(med / RAYLEIGH_MEDIAN, float(np.percentile(angle, 95)) / RAYLEIGH_P95), med


__all__ = ['QuaternionNoise', 'direction_noise', 'gyro_noise', 'quaternion_noise']
