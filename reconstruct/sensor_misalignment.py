"""A vector sensor's constant misalignment against the body, estimated over a pass.

Model: the sensor reads ``b = exp([m]×) u`` where ``u = A ref`` is its target direction in
body axes under the attitude A (``body_from_gcrf``) and m a small constant rotation vector
(body axes, rad): the rotation between the sensor's true axes and the axes the mission
states. To first order the residual is ``r = b − u = m × u = −[u]× m``: two equations per
reading (the component along u carries nothing), solved by weighted least squares.

Each reading's covariance in the plane normal to u is the sensor's σ² plus the attitude's
own uncertainty turned into that plane (``[u]× P [u]×ᵀ``); only epochs where the attitude
rests on the most precise sensor (``anchored``: near one of its accepted readings) and is
known five times better than the sensor reads are used, so the estimate is against the
most precise sensor and not against the sensor itself. Readings
beyond five σ of the first solution are dropped and the solution taken again.
Observability: a direction that stays fixed in body axes leaves the rotation about it
unseen; the covariance then says so (that axis's σ is large).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Misalignment:
    """One sensor's estimate.

    Attributes:
        sensor: Its name.
        rotvec_rad: m, body axes, rad (3,).
        covariance: Its covariance, rad² (3, 3).
        readings: The readings used.
        residual_rad: RMS angle between readings and model after the correction, rad.
    """

    sensor: str
    rotvec_rad: NDArray[np.float64]
    covariance: NDArray[np.float64]
    readings: int
    residual_rad: float

    @property
    def sigma_rad(self) -> NDArray[np.float64]:
        """1σ per body axis, rad (3,)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def as_dict(self) -> dict:
        """JSON-ready, degrees (``summary.json`` ``misalignments``)."""
        return {
            'rotvec_deg': np.degrees(self.rotvec_rad).tolist(),
            'sigma_deg': np.degrees(self.sigma_rad).tolist(),
            'angle_deg': float(np.degrees(np.linalg.norm(self.rotvec_rad))),
            'readings': self.readings,
            'residual_deg': float(np.degrees(self.residual_rad)),
        }


def _skew(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """[u]× for each row (N, 3, 3)."""
    z = np.zeros(len(u))
    return np.stack(
        [np.stack([z, -u[:, 2], u[:, 1]], 1), np.stack([u[:, 2], z, -u[:, 0]], 1),
         np.stack([-u[:, 1], u[:, 0], z], 1)], axis=1,
    )  # fmt: skip


def _plane(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Two unit vectors normal to each u, as rows (N, 2, 3)."""
    helper = np.where(np.abs(u[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return np.stack([e1, np.cross(u, e1)], axis=1)


def _solve(h, r, w) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Weighted least squares over rows: h (N, 2, 3), r (N, 2), w (N, 2, 2) → (m, cov)."""
    hw = np.swapaxes(h, 1, 2) @ w  # (N, 3, 2): hᵀ w per row, then summed over rows
    normal = (hw @ h).sum(axis=0)
    rhs = (hw @ r[:, :, None]).sum(axis=0)[:, 0]
    cov = np.linalg.pinv(normal)
    return cov @ rhs, cov


def estimate_misalignment(
    sensor: str,
    body: NDArray[np.float64],
    predicted: NDArray[np.float64],
    sigma_rad: float,
    attitude_cov: NDArray[np.float64],
    anchored: NDArray[np.bool_] | None = None,
) -> Misalignment | None:
    """The module's estimate.

    Args:
        sensor: The sensor's name.
        body: Its readings, body axes (N, 3) (normalized here; NaN rows skipped).
        predicted: Its target direction in body axes under the estimated attitude (N, 3).
        sigma_rad: Its noise, rad.
        attitude_cov: The attitude-error covariance at the same epochs (N, 3, 3), rad².
        anchored: The epochs where the attitude rests on the most precise sensor (near one of
            its accepted readings); None: every epoch. A covariance alone does not say it:
            a filter led off by this very sensor is confident and wrong.

    Returns:
        The estimate, or None with fewer than 20 usable readings.
    """
    ok = np.all(np.isfinite(body), axis=1) & np.all(np.isfinite(predicted), axis=1)
    ok &= np.trace(attitude_cov, axis1=1, axis2=2) / 3.0 < (sigma_rad / 5.0) ** 2
    if anchored is not None:
        ok &= anchored
    if ok.sum() < 20:
        return None
    b = body[ok] / np.linalg.norm(body[ok], axis=1, keepdims=True)
    u = predicted[ok] / np.linalg.norm(predicted[ok], axis=1, keepdims=True)
    e = _plane(u)
    sk = _skew(u)
    h = -np.einsum('nai,nij->naj', e, sk)
    r = np.einsum('nai,ni->na', e, b - u)
    es = e @ sk  # (N, 2, 3); the attitude error's covariance seen in the plane: es P esᵀ
    att = es @ attitude_cov[ok] @ np.swapaxes(es, 1, 2)
    w = np.linalg.inv(att + np.eye(2) * sigma_rad**2)
    keep = np.ones(len(u), dtype=bool)
    for _ in range(2):
        m, cov = _solve(h[keep], r[keep], w[keep])
        left = r - np.einsum('naj,j->na', h, m)
        chi = np.einsum('na,nab,nb->n', left, w, left)
        keep = chi <= 25.0 * 2  # five σ in each of the two components
        if keep.sum() < 20:  # not a small misalignment: the readings disagree wholesale
            return None
    residual = float(np.sqrt(np.mean(np.sum(left[keep] ** 2, axis=1))))
    return Misalignment(sensor, m, cov, int(keep.sum()), residual)


__all__ = ['Misalignment', 'estimate_misalignment']
