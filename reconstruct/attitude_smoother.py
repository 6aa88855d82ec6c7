"""Rauch–Tung–Striebel smoothing of an MEKF pass (post-pass analysis may use the future).

With the forward record (filtered state and covariance, predicted state and covariance, the
transition of each step), the backward pass gives, for k = N−2 … 0,
  C_k = P_f(k) Φ_{k+1}ᵀ P_p(k+1)⁻¹,
  δx_s(k) = C_k [ −rotvec(q_s(k+1) ⊗ q_p(k+1)⁻¹), b_s(k+1) − b_p(k+1) ],
  q_s(k) = exp(−δθ_s) ⊗ q_f(k),  b_s(k) = b_f(k) + δb_s,
  P_s(k) = P_f(k) + C_k (P_s(k+1) − P_p(k+1)) C_kᵀ,
in the error coordinates of the filter (R_true = (I − [δθ]×) R). The gains are computed for
all steps at once (batched solves); only the short recursion runs step by step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from reconstruct.attitude_filter import ErrorCovariance, FilterRecord
from sensors.quaternions import compose_xyzw, rotvec_from_xyzw, xyzw_from_rotvec

_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class SmoothedPass(ErrorCovariance):
    """Smoothed attitude, bias, covariance and gyro calibration (arrays over N steps).

    ``calibration`` holds the scale factors then misalignments when the filter estimated
    them (N, nx − 6), else (N, 0).
    """

    t_ns: NDArray[np.int64]
    q: NDArray[np.float64]
    bias: NDArray[np.float64]
    p: NDArray[np.float64]
    calibration: NDArray[np.float64] | None = None


def _parameters(bias: NDArray[np.float64], calibration: NDArray[np.float64]) -> NDArray[np.float64]:
    """The gyro parameters [b, s, m] per epoch (N, nx − 3)."""
    if calibration.size == 0:
        return np.ascontiguousarray(bias)
    return np.ascontiguousarray(np.hstack([bias, calibration]))


def rts_smooth(rec: FilterRecord, *, backend: str = 'compiled') -> SmoothedPass:
    """The RTS smoother of a forward MEKF record (``backend``: ``compiled`` or ``numpy``)."""
    n = len(rec.t_ns)
    c_f = _parameters(rec.bias, rec.calibration)
    c_p = _parameters(rec.bias_pred, rec.calibration_pred)
    q_s, c_s, p_s = rec.q.copy(), c_f.copy(), rec.p.copy()
    if n >= 2 and backend == 'compiled':  # the gain of each epoch in the loop
        from reconstruct.mekf_kernel import rts_loop

        q_s, c_s, p_s, singular = rts_loop(rec.q, c_f, rec.p, rec.q_pred, c_p, rec.p_pred, rec.phi)
        if singular >= 0:
            msg = (
                f'the predicted covariance of filter epoch {singular} is singular: no smoother gain'
            )
            raise np.linalg.LinAlgError(msg)
    elif n >= 2:
        # C_kᵀ = P_p(k+1)⁻¹ Φ_{k+1} P_f(k), all k at once
        gains = np.ascontiguousarray(
            np.transpose(np.linalg.solve(rec.p_pred[1:], rec.phi[1:] @ rec.p[:-1]), (0, 2, 1))
        )
        for k in range(n - 2, -1, -1):
            g = gains[k]
            dtheta = -rotvec_from_xyzw(compose_xyzw(q_s[k + 1], rec.q_pred[k + 1] * _CONJ))
            dx = g @ np.concatenate([dtheta, c_s[k + 1] - c_p[k + 1]])
            q = compose_xyzw(xyzw_from_rotvec(-dx[:3]), rec.q[k])
            q_s[k] = q / np.linalg.norm(q)
            c_s[k] = c_f[k] + dx[3:]
            p_s[k] = rec.p[k] + g @ (p_s[k + 1] - rec.p_pred[k + 1]) @ g.T
    return SmoothedPass(rec.t_ns, q_s, c_s[:, :3], p_s, c_s[:, 3:])


__all__ = ['SmoothedPass', 'rts_smooth']
