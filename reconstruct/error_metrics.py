"""Attitude error measures: total, heading and inclination (as BROAD's published figures).

The error rotation between an estimate and a reference, both ``ref_from_body`` (e.g. ENU from
sensor), is taken in the reference frame, E = R_ref R_est⁻¹, and split into its twist about the
reference vertical (the heading error) and the remaining swing (the inclination error):
heading = 2 atan2(e_z, e_w), inclination = 2 arccos √(e_w² + e_z²), total = the angle of E.
No heading offset is removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sensors.quaternions import compose_xyzw

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class ErrorSplit:
    """Per-sample errors, rad."""

    total: NDArray[np.float64]
    heading: NDArray[np.float64]
    inclination: NDArray[np.float64]

    def rms_deg(self, mask: NDArray[np.bool_] | None = None) -> tuple[float, float, float]:
        """RMS of total, heading and inclination over finite (and masked) samples, degrees."""
        ok = np.isfinite(self.total) if mask is None else np.isfinite(self.total) & mask
        return tuple(
            float(np.degrees(np.sqrt(np.mean(x[ok] ** 2))))
            for x in (self.total, self.heading, self.inclination)
        )  # type: ignore[return-value]


def heading_inclination_errors(
    ref_from_body_est: NDArray, ref_from_body_ref: NDArray, vertical_axis: int = 2
) -> ErrorSplit:
    """Split the error rotation R_ref R_est⁻¹ (reference frame) into heading and inclination.

    Args:
        ref_from_body_est: Estimated quaternions, scalar last, (N, 4).
        ref_from_body_ref: Reference (truth) quaternions, scalar last, (N, 4) (NaN rows allowed).
        vertical_axis: The reference frame's vertical (2: z, ENU's up).
    """
    e = compose_xyzw(
        np.asarray(ref_from_body_ref, float), np.asarray(ref_from_body_est, float) * _CONJ
    )
    e = np.where(e[:, 3:] < 0, -e, e)
    ew, ez = e[:, 3], e[:, vertical_axis]
    heading = 2 * np.arctan2(ez, ew)
    heading = (heading + np.pi) % (2 * np.pi) - np.pi
    inclination = 2 * np.arccos(np.clip(np.sqrt(ew**2 + ez**2), 0.0, 1.0))
    total = 2 * np.arccos(np.clip(np.abs(ew), 0.0, 1.0))
    return ErrorSplit(total, heading, inclination)


__all__ = ['ErrorSplit', 'heading_inclination_errors']
