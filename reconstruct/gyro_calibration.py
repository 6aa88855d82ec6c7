"""The rate-gyro model the filter can calibrate: bias, scale factors, misalignments.

    ω_m = (I + S + M) ω + b + noise

with ω the true body rate (rad/s, body axes), S = diag(s) the scale-factor errors
(dimensionless), M the misalignments (rad, zero diagonal: M[i, j] is how much of the rate
about axis j the gyro of axis i sees) and b the bias. The filter's gyro parameters are
c = [b, s, m] (s and m only when estimated), m = (M_xy, M_xz, M_yx, M_yz, M_zx, M_zy).
The corrected rate is ω̂ = A (ω_m − b̂) with A = (I + Ŝ + M̂)⁻¹, and to first order the
rate error is

    ω − ω̂ = −A (δb + diag(ω̂) δs + W(ω̂) δm),   W(ω̂)[i, (i, j)] = ω̂_j,

which is what the attitude error integrates (``attitude_filter._propagate``). The compiled
loop (``mekf_kernel``) has the same two functions for numba.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: The off-diagonal (i, j) of M in the order of m.
MISALIGNMENT_PAIRS = ((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))


@dataclass(frozen=True)
class GyroParameters:
    """Which gyro parameters are estimated: the layout of c = [b, s, m].

    Attributes:
        scale_factor: Estimate the three scale factors.
        misalignment: Estimate the six misalignments.
    """

    scale_factor: bool = False
    misalignment: bool = False

    @classmethod
    def from_size(cls, size: int) -> GyroParameters:
        """The layout of a parameter vector of ``size`` 3, 6, 9 or 12."""
        if size not in (3, 6, 9, 12):
            msg = f'gyro parameters: expected 3, 6, 9 or 12 values, found {size}'
            raise ValueError(msg)
        return cls(scale_factor=size in (6, 12), misalignment=size in (9, 12))

    @property
    def n_scale(self) -> int:
        """3 when the scale factors are estimated, else 0."""
        return 3 if self.scale_factor else 0

    @property
    def size(self) -> int:
        """Length of c."""
        return 3 + self.n_scale + (6 if self.misalignment else 0)

    def matrix(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """I + S + M."""
        m = np.eye(3)
        if self.scale_factor:
            m[np.diag_indices(3)] += c[3:6]
        if self.misalignment:
            off = 3 + self.n_scale
            for col, (i, j) in enumerate(MISALIGNMENT_PAIRS):
                m[i, j] += c[off + col]
        return m

    def correct(self, c: NDArray[np.float64], w_meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """ω̂ = (I + Ŝ + M̂)⁻¹ (ω_m − b̂)."""
        return np.linalg.solve(self.matrix(c), w_meas - c[:3])

    def correct_many(
        self, c: NDArray[np.float64], w_meas: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``correct`` for N epochs at once: c (N, size), ω_m (N, 3) → (N, 3)."""
        m = np.broadcast_to(np.eye(3), (len(c), 3, 3)).copy()
        if self.scale_factor:
            m[:, [0, 1, 2], [0, 1, 2]] += c[:, 3:6]
        if self.misalignment:
            off = 3 + self.n_scale
            for col, (i, j) in enumerate(MISALIGNMENT_PAIRS):
                m[:, i, j] += c[:, off + col]
        return np.linalg.solve(m, (w_meas - c[:, :3])[..., None])[..., 0]

    def rate_jacobian(self, c: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂(ω̂ − ω)/∂δc = A [I | diag(ω̂) | W(ω̂)], (3, size): minus the rate error's."""
        cols = [np.eye(3)]
        if self.scale_factor:
            cols.append(np.diag(w))
        if self.misalignment:
            wm = np.zeros((3, 6))
            for col, (i, j) in enumerate(MISALIGNMENT_PAIRS):
                wm[i, col] = w[j]
            cols.append(wm)
        return np.linalg.solve(self.matrix(c), np.hstack(cols))


__all__ = ['MISALIGNMENT_PAIRS', 'GyroParameters']
