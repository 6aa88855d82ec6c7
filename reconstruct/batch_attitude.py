"""Batch representations of an attitude angle over an interval (the Hipparcos practice, Bois §6).

Between gas jets the attitude evolves smoothly and the jets change its rates: an attitude
angle over a revolution is represented either

- by **cubic splines between jet epochs**: one cubic per inter-jet interval, continuous in value
  at each jet (the rate may jump there), fitted by constrained least squares (the continuity
  equations solved with the normal equations, KKT form); or
- by **a shared-harmonic series** (Donati's model, the thesis's eq. 97): per interval i a
  linear term cᵢ + nᵢ (t − Tᵢ₋₁), and harmonics of the spin angle γ₀ = ω t + γ̄₀ shared by all
  intervals, Σₖ sₖ sin kγ₀ + cₖ cos kγ₀, k = 1 … K (K ≈ 15 for Hipparcos), fitted by linear least
  squares.

Both return the fitted values, the residuals, the parameters and their formal errors (the
covariance σ̂² (AᵀA)⁻¹ of the least-squares solution, σ̂ from the residuals unless given).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class BatchFit:
    """A least-squares fit of one angle.

    Attributes:
        parameters: The fitted parameters (layout per model, see the fitting function).
        covariance: Their covariance (formal errors: the square roots of its diagonal).
        fitted: Model values at the samples.
        residuals: Observed − fitted.
        sigma: The noise level used (σ̂ from the residuals, or the one given).
    """

    parameters: NDArray[np.float64]
    covariance: NDArray[np.float64]
    fitted: NDArray[np.float64]
    residuals: NDArray[np.float64]
    sigma: float

    @property
    def formal_errors(self) -> NDArray[np.float64]:
        """1σ of each parameter."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def rms(self) -> float:
        """RMS of the residuals."""
        return float(np.sqrt(np.mean(self.residuals**2)))


def _interval_index(t: NDArray, bounds: NDArray) -> NDArray[np.int64]:
    return np.clip(np.searchsorted(bounds, t, side='right') - 1, 0, len(bounds) - 2)


def fit_splines_between_jets(
    t_s: ArrayLike, angle: ArrayLike, jets_s: ArrayLike, *, sigma: float | None = None
) -> BatchFit:
    """One cubic per inter-jet interval, continuous in value at the jets.

    Args:
        t_s: Sample times, s (increasing).
        angle: Observed angle, rad.
        jets_s: Jet epochs inside the span, s.
        sigma: The measurement noise if known (else estimated from the residuals).

    Returns:
        The fit; ``parameters`` are (a, b, c, d) of each interval in order, the cubic being
        a + bτ + cτ² + dτ³ with τ = t − (the interval's start).
    """
    t = np.asarray(t_s, dtype=np.float64)
    y = np.asarray(angle, dtype=np.float64)
    bounds = np.concatenate([[t[0]], np.sort(np.asarray(jets_s, dtype=np.float64)), [t[-1]]])
    m = len(bounds) - 1
    seg = _interval_index(t, bounds)
    tau = t - bounds[seg]
    a = np.zeros((t.size, 4 * m))
    for p in range(4):
        a[np.arange(t.size), 4 * seg + p] = tau**p
    # continuity at each jet: cubic i at its end = cubic i+1 at its start
    c = np.zeros((m - 1, 4 * m))
    for i in range(m - 1):
        h = bounds[i + 1] - bounds[i]
        c[i, 4 * i : 4 * i + 4] = [1.0, h, h**2, h**3]
        c[i, 4 * (i + 1)] = -1.0
    return _constrained_fit(a, y, c, sigma)


def fit_shared_harmonics(
    t_s: ArrayLike,
    angle: ArrayLike,
    jets_s: ArrayLike,
    omega: float,
    *,
    harmonics: int = 15,
    gamma_bar: float = 0.0,
    sigma: float | None = None,
) -> BatchFit:
    """Donati's model: linear terms per inter-jet interval, harmonics of γ₀ shared.

    Returns:
        The fit; ``parameters`` are (c₁, n₁, c₂, n₂, …, s₁, c₁, s₂, c₂, … s_K, c_K): the linear
        terms of each interval, then the sine and cosine coefficients of each harmonic.
    """
    t = np.asarray(t_s, dtype=np.float64)
    y = np.asarray(angle, dtype=np.float64)
    bounds = np.concatenate([[t[0]], np.sort(np.asarray(jets_s, dtype=np.float64)), [t[-1]]])
    m = len(bounds) - 1
    seg = _interval_index(t, bounds)
    a = np.zeros((t.size, 2 * m + 2 * harmonics))
    rows = np.arange(t.size)
    a[rows, 2 * seg] = 1.0
    a[rows, 2 * seg + 1] = t - bounds[seg]
    gamma0 = omega * t + gamma_bar
    for k in range(1, harmonics + 1):
        a[:, 2 * m + 2 * (k - 1)] = np.sin(k * gamma0)
        a[:, 2 * m + 2 * (k - 1) + 1] = np.cos(k * gamma0)
    return _constrained_fit(a, y, None, sigma)


def _constrained_fit(a: NDArray, y: NDArray, c: NDArray | None, sigma: float | None) -> BatchFit:
    """Least squares of A x ≈ y subject to C x = 0 (KKT), with the formal covariance."""
    n = a.shape[1]
    # scale columns for conditioning (τ³ over hundreds of seconds spans many decades)
    scale = np.maximum(np.sqrt(np.sum(a * a, axis=0)), 1e-300)
    a_s = a / scale
    ata = a_s.T @ a_s
    if c is None or c.shape[0] == 0:
        inv = np.linalg.inv(ata)
        x_s = inv @ (a_s.T @ y)
        cov_s = inv
    else:
        c_s = c / scale
        k = c.shape[0]
        kkt = np.block([[ata, c_s.T], [c_s, np.zeros((k, k))]])
        kkt_inv = np.linalg.inv(kkt)
        x_s = (kkt_inv @ np.concatenate([a_s.T @ y, np.zeros(k)]))[:n]
        cov_s = kkt_inv[:n, :n]
    fitted = a_s @ x_s
    res = y - fitted
    dof = max(y.size - n + (0 if c is None else c.shape[0]), 1)
    s = float(np.sqrt(res @ res / dof)) if sigma is None else float(sigma)
    return BatchFit(x_s / scale, s**2 * cov_s / np.outer(scale, scale), fitted, res, s)


__all__ = ['BatchFit', 'fit_shared_harmonics', 'fit_splines_between_jets']
