"""Steps of the body rate seen as kinks in an attitude error: a star tracker against a prediction.

Differencing consecutive quaternion readings into rates multiplies the attitude noise by
√2/Δt (at 2 Hz, a tracker's 50″ about its boresight become 140″/s of rate noise), and a
window mean of such rates only sees the window's two end readings. A step δω of the rate
away from the prediction is a change of slope of the attitude error e(t) =
−rotvec(q_tracker ⊗ q_predicted⁻¹) (body axes, rad), so the detector fits a straight line to
e on each side of every epoch (least squares over ``window_s``, every reading used) and
compares the slopes: with the readings' noise covariance Σ (estimated robustly from second
differences, E[(e₊ − 2e + e₋)(…)ᵀ] = 6Σ), each slope's covariance is Σ / Sₜₜ, Sₜₜ being the
sum of squared time offsets from the window's mean time. A change is flagged where it exceeds
the threshold and six times its own noise in that covariance's metric (so the boresight's
larger noise counts for what it is), and dated by the maximum-likelihood kink (a continuous
two-line fit) in the windows about the peak of that statistic.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from replay.analysis.gyro_bias_steps import BiasStep, robust_covariance, strongest_peaks

#: Fewest readings on each side of an epoch for its slopes to be compared.
MIN_READINGS = 10


def _window_slopes(s, e, i0, i1):
    """Least-squares slopes of e over rows [i0, i1) for many windows, and their Sₜₜ."""
    c1 = np.concatenate([[0.0], np.cumsum(np.ones_like(s))])
    cs = np.concatenate([[0.0], np.cumsum(s)])
    css = np.concatenate([[0.0], np.cumsum(s * s)])
    ce = np.vstack([np.zeros(3), np.cumsum(e, axis=0)])
    cse = np.vstack([np.zeros(3), np.cumsum(s[:, None] * e, axis=0)])
    n = c1[i1] - c1[i0]
    sx, sxx = cs[i1] - cs[i0], css[i1] - css[i0]
    se, sxe = ce[i1] - ce[i0], cse[i1] - cse[i0]
    with np.errstate(invalid='ignore', divide='ignore'):
        stt = sxx - sx * sx / n
        slope = (sxe - sx[:, None] * se / n[:, None]) / stt[:, None]
    return slope, stt, n


def detect_slope_changes(
    t_ns: NDArray[np.int64],
    error: NDArray[np.float64],
    *,
    window_s: float = 60.0,
    threshold_rad_s: float = 2.5e-5,
) -> list[BiasStep]:
    """Changes of slope of an attitude error series (see the module docstring).

    Args:
        t_ns: Reading epochs, int64 ns, increasing.
        error: Attitude error at each reading, small rotation vectors, body axes, rad (M, 3).
        window_s: Length of the line fitted on each side.
        threshold_rad_s: Smallest change of rate reported.

    Returns:
        One ``BiasStep`` per change: epoch of the kink, change of rate (after − before, rad/s,
        body axes), and the 1σ of that change on its noisiest axis.
    """
    m = t_ns.size
    if m < 2 * MIN_READINGS + 2:
        return []
    s = (t_ns - t_ns[0]) * 1e-9
    e = np.asarray(error, dtype=np.float64)
    cov = robust_covariance(e[2:] - 2.0 * e[1:-1] + e[:-2], 6.0)
    k = np.arange(m)
    lo = np.searchsorted(s, s - window_s)
    hi = np.searchsorted(s, s + window_s, side='right')
    before, stt_b, n_b = _window_slopes(s, e, lo, k + 1)
    after, stt_a, n_a = _window_slopes(s, e, k, hi)
    full = (s - window_s >= 0.0) & (s + window_s <= s[-1])
    full &= (n_b >= MIN_READINGS) & (n_a >= MIN_READINGS) & (stt_b > 0) & (stt_a > 0)
    spread = np.where(
        full, 1.0 / np.where(full, stt_b, 1.0) + 1.0 / np.where(full, stt_a, 1.0), 1.0
    )
    delta = np.where(full[:, None], after - before, 0.0)
    info = np.linalg.inv(cov)
    whitened = np.einsum('ni,ij,nj->n', delta, info, delta) / spread
    flagged = full & (np.linalg.norm(delta, axis=1) > threshold_rad_s) & (whitened > 36.0)
    worst = float(np.sqrt(np.linalg.eigvalsh(cov)[-1]))
    steps = []
    for p in strongest_peaks(flagged, whitened, s, window_s):
        j, change = hinge_fit(s[lo[p] : hi[p]], e[lo[p] : hi[p]], info)
        steps.append(BiasStep(int(t_ns[lo[p] + j]), change, worst * float(np.sqrt(spread[p]))))
    return steps


def hinge_fit(
    s: NDArray[np.float64], e: NDArray[np.float64], info: NDArray[np.float64]
) -> tuple[int, NDArray[np.float64]]:
    """The maximum-likelihood kink of a series: e ≈ a + b s + c max(0, s − s_j).

    Every reading j is tried as the kink (the fit's cost tr(Σ⁻¹ RᵀR), with the residuals R,
    is the likelihood under the noise covariance Σ = ``info``⁻¹; the regressors are the same on
    the three axes, so each axis is an ordinary least-squares fit). Returns the kink's index
    and c, the change of slope (rad/s).
    """
    x = s - s.mean()
    best, best_j, best_c = np.inf, len(s) // 2, np.zeros(3)
    for j in range(2, len(s) - 2):
        design = np.column_stack([np.ones_like(x), x, np.maximum(0.0, x - x[j])])
        coef, *_ = np.linalg.lstsq(design, e, rcond=None)
        r = e - design @ coef
        cost = float(np.einsum('ni,ij,nj->', r, info, r))
        if cost < best:
            best, best_j, best_c = cost, j, coef[2]
    return best_j, best_c


__all__ = ['MIN_READINGS', 'detect_slope_changes', 'hinge_fit']
