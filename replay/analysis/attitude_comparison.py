"""Attitudes compared: error rotation vectors, the smoother's 3σ ellipsoid, LVLH angles.

An error is the rotation vector of ``q_ref ⊗ q_est⁻¹`` in body axes (rad): the rotation that
takes the estimate onto the reference, the same small-angle error the filter's covariance
describes, so that NEES = eᵀ P⁻¹ e tests the covariance against the truth.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from replay.prediction.attitude_laws import LocalOrbitalLaw
from sensors.orbit import OrbitSource
from sensors.quaternions import compose_xyzw, rotvec_from_xyzw

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def attitude_error(q_ref: NDArray[np.float64], q_est: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector (body axes, rad) of ``q_ref ⊗ q_est⁻¹``: how far the estimate is off."""
    return rotvec_from_xyzw(compose_xyzw(q_ref, q_est * _CONJ))


def lvlh_cardan_angles(
    orbit: OrbitSource, t_ns: NDArray[np.int64], body_from_gcrf: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Roll, pitch, yaw of the body in LVLH, rad (N, 3): the 3-2-1 Cardan angles.

    ``lvlh_from_body = Rz(yaw) · Ry(pitch) · Rx(roll)``, LVLH as the nadir law defines it
    (z towards the Earth's centre, y opposite the orbital momentum). An Earth-pointing
    spacecraft on its law reads (0, 0, 0). At pitch ±90° roll and yaw are one rotation:
    roll then reads 0 and yaw carries it.

    Args:
        orbit: The spacecraft's orbit (GCRF).
        t_ns: Epochs, UTC int64 ns.
        body_from_gcrf: Attitude quaternions (x, y, z, w), (N, 4); NaN rows give NaN angles.
    """
    from scipy.spatial.transform import Rotation

    lvlh_from_gcrf = LocalOrbitalLaw(orbit, 'lvlh').attitude(t_ns).body_from_gcrf_xyzw
    body_from_lvlh = compose_xyzw(
        np.asarray(body_from_gcrf, dtype=np.float64), lvlh_from_gcrf * _CONJ
    )
    out = np.full((len(t_ns), 3), np.nan)
    ok = np.all(np.isfinite(body_from_lvlh), axis=1)
    if ok.any():
        with warnings.catch_warnings():
            # at pitch ±90° scipy folds roll into yaw and warns once per call: expected here
            warnings.filterwarnings('ignore', 'Gimbal lock detected', UserWarning)
            out[ok] = Rotation.from_quat(body_from_lvlh[ok]).inv().as_euler('ZYX')[:, ::-1]
    return out


# χ² quantile of 3 degrees of freedom at 99.73 %: the 3-D region that ±3σ is in one dimension
CHI2_3DOF_3SIGMA = 14.156


@dataclass
class Comparison:
    """An attitude series compared with the reconstruction at its epochs.

    Attributes:
        name: The reference (``prediction``, ``truth``, ``onboard``).
        t_ns: Epochs, UTC int64 ns, (N,).
        error: Rotation vector from the reconstruction to the reference, body axes, rad (N, 3).
        cov: The smoother's attitude-error covariance at the same epochs, rad² (N, 3, 3).
    """

    name: str
    t_ns: NDArray[np.int64]
    error: NDArray[np.float64]
    cov: NDArray[np.float64]

    @property
    def sigma(self) -> NDArray[np.float64]:
        """The smoother's 1σ about each body axis, rad (N, 3)."""
        return np.sqrt(np.diagonal(self.cov, axis1=1, axis2=2))

    @property
    def angle(self) -> NDArray[np.float64]:
        """Total error angle, rad."""
        return np.linalg.norm(self.error, axis=1)

    @property
    def nees(self) -> NDArray[np.float64]:
        """Normalized estimation error squared, eᵀ P⁻¹ e (χ² with 3 degrees of freedom)."""
        return np.einsum(
            'ni,ni->n', self.error, np.linalg.solve(self.cov, self.error[..., None])[..., 0]
        )

    @property
    def inside_3sigma(self) -> float:
        """Fraction of epochs inside the smoother's 3σ ellipsoid (NEES ≤ 14.16).

        That is the 3-D region holding 99.73 % of a consistent estimate's errors, as ±3σ does
        in one dimension.
        """
        ok = self.nees <= CHI2_3DOF_3SIGMA
        return float(ok.mean()) if ok.size else float('nan')

    @property
    def inside_3sigma_axes(self) -> float:
        """Fraction of epochs inside ±3σ about every body axis at once.

        A box, stricter than the ellipsoid: 99.19 % for a consistent estimate with
        uncorrelated axes.
        """
        ok = np.all(np.abs(self.error) <= 3 * self.sigma, axis=1)
        return float(ok.mean()) if ok.size else float('nan')


__all__ = ['CHI2_3DOF_3SIGMA', 'Comparison', 'attitude_error', 'lvlh_cardan_angles']
