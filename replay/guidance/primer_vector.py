"""Minimum-fuel impulsive transfers by primer-vector iteration (RDV-IND2, Kara-Zaitri §6.3.3).

The fixed-time problem min Σ‖Δvᵢ‖₂ subject to Σ M(tᵢ) Δvᵢ = b (M(t) = Φ(t_f, t) B, b the
free-drift miss, both from ``impulse_planning``) has the dual (Carter's conditions, Neustadt)

    max λᵀb   subject to   ‖p(t)‖₂ ≤ 1 for all t in [t₁, t_f],   p(t) = M(t)ᵀλ,

and p is the primer vector: impulses sit where ‖p‖ = 1, along p (Lawden's CN2–CN3,
Carter's CNS1–CNS8). RDV-IND2 adds an impulse where the primer norm peaks above one and moves
or drops impulses until it stays ≤ 1. Here that iteration is carried out on the dual: each
iteration solves the problem restricted to the current impulse dates (a small convex program:
λ has 4 components in the plane, 6 in space), locates the primer's maximum over the transfer
(a fine scan, then a bounded scalar refinement), adds that date, and keeps only the dates where
the primer touches one. When the maximum is ≤ 1 + tol the plan is optimal to that tolerance
(λ/(1 + tol) is feasible for the full dual), and the magnitudes follow from Σ M(tᵢ) pᵢ Δvᵢ = b
with Δvᵢ ≥ 0 (non-negative least squares). At most n impulses remain (n = 4 in the plane: the
Neustadt bound). The primer history of every iteration is kept for the report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize, minimize_scalar, nnls

from replay.guidance.impulse_planning import ImpulsePlan, TransferProblem


@dataclass(frozen=True)
class PrimerIteration:
    """One iteration of the primer-vector method.

    Attributes:
        dates_s: Impulse dates of the restricted problem, s.
        cost: Its optimal cost (Σ‖Δv‖₂), m/s.
        max_primer: Largest primer norm over the transfer.
        max_primer_date_s: Where it is reached, s.
    """

    dates_s: NDArray[np.float64]
    cost: float
    max_primer: float
    max_primer_date_s: float


@dataclass(frozen=True)
class PrimerSolution:
    """The optimal plan, its primer vector and the iteration history.

    Attributes:
        plan: The impulses (``method='rdv_ind2'``).
        multiplier: λ, the dual solution on the problem's state rows (same units as b⁻¹·m/s).
        history: Every iteration.
        grid_s: Times the final primer is sampled at, s.
        primer: The final primer vector at ``grid_s``, (K, m).
    """

    plan: ImpulsePlan
    multiplier: NDArray[np.float64]
    history: list[PrimerIteration]
    grid_s: NDArray[np.float64]
    primer: NDArray[np.float64]

    @property
    def primer_norm(self) -> NDArray[np.float64]:
        """‖p(t)‖ on ``grid_s``."""
        return np.linalg.norm(self.primer, axis=1)


def _restricted_dual(
    m_dates: NDArray[np.float64], b: NDArray[np.float64], start: NDArray[np.float64], bound: float
) -> NDArray[np.float64]:
    """Maximize λᵀb s.t. ‖M_iᵀλ‖² ≤ 1 for the given dates, |λ_j| ≤ bound (scaled units)."""

    def cons(lam):
        p = np.einsum('knm,n->km', m_dates, lam)
        return 1.0 - np.sum(p * p, axis=1)

    def cons_jac(lam):
        p = np.einsum('knm,n->km', m_dates, lam)
        return -2.0 * np.einsum('km,knm->kn', p, m_dates)

    res = minimize(
        lambda lam: -lam @ b,
        start,
        jac=lambda lam: -b,
        method='SLSQP',
        constraints=[{'type': 'ineq', 'fun': cons, 'jac': cons_jac}],
        bounds=[(-bound, bound)] * b.size,
        options={'maxiter': 500, 'ftol': 1e-15},
    )
    return res.x


def _impulses_along_primer(dates, lam, b, m_at):
    """Impulses at ``dates`` along the primer, magnitudes ≥ 0 meeting Σ M p Δv = b (NNLS)."""
    directions = np.array([m_at(t).T @ lam for t in dates])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    columns = np.array([m_at(t) @ d for t, d in zip(dates, directions, strict=True)]).T
    mags, residual = nnls(columns, b)
    return directions, mags, float(residual)


def _touching_peaks(problem, grid_s, m_grid, lam, primer_norm) -> list[float]:
    """Local maxima of ‖p‖ over the transfer (ends included) where it reaches one."""
    norms = np.linalg.norm(np.einsum('knm,n->km', m_grid, lam), axis=1)
    peaks = []
    for k in range(norms.size):
        left = norms[k - 1] if k > 0 else -np.inf
        right = norms[k + 1] if k + 1 < norms.size else -np.inf
        if norms[k] < left or norms[k] < right or norms[k] < 1.0 - 1e-3:
            continue
        if k in (0, norms.size - 1):
            peaks.append(float(grid_s[k]))
            continue
        best = minimize_scalar(
            lambda t: -primer_norm(t, lam),
            bounds=(grid_s[k - 1], grid_s[k + 1]),
            method='bounded',
            options={'xatol': 1e-10 * (problem.tf_s - problem.t1_s)},
        )
        peaks.append(float(best.x))
    # A plateau gives several adjacent samples: keep one date per peak.
    merged: list[float] = []
    for t in peaks:
        if not merged or t - merged[-1] > 2.5 * (grid_s[1] - grid_s[0]):
            merged.append(t)
    return merged


def rdv_ind2(
    problem: TransferProblem,
    *,
    tolerance: float = 1e-4,
    grid: int = 4001,
    max_iterations: int = 100,
) -> PrimerSolution:
    """The L2-optimal impulsive transfer by primer-vector iteration.

    Args:
        problem: The transfer (its start and end dates are fixed impulse dates; impulses there
            may vanish).
        tolerance: Stop when the primer norm stays ≤ 1 + tolerance over the transfer.
        grid: Samples of the transfer the primer is scanned on.
        max_iterations: Iteration cap.

    Returns:
        The plan, the multiplier, the final primer and the iteration history.
    """
    b_raw = problem.free_drift_miss()
    grid_s = np.linspace(problem.t1_s, problem.tf_s, grid)
    m_grid_raw = problem.impulse_effect(grid_s)
    # Row scaling so that λ's components are commensurate (positions and velocities mix).
    scale = 1.0 / np.maximum(np.abs(m_grid_raw).max(axis=(0, 2)), 1e-300)
    m_grid = m_grid_raw * scale[None, :, None]
    b = b_raw * scale
    bound = 1e6

    def m_at(t: float) -> NDArray[np.float64]:
        return problem.impulse_effect([t])[0] * scale[:, None]

    def primer_norm(t: float, lam: NDArray[np.float64]) -> float:
        return float(np.linalg.norm(m_at(t).T @ lam))

    dates = [problem.t1_s, problem.tf_s]
    lam = np.zeros(b.size)
    history: list[PrimerIteration] = []
    for _ in range(max_iterations):
        m_dates = np.array([m_at(t) for t in dates])
        lam = _restricted_dual(m_dates, b, lam, bound)
        norms = np.linalg.norm(np.einsum('knm,n->km', m_grid, lam), axis=1)
        k = int(np.argmax(norms))
        lo, hi = grid_s[max(k - 1, 0)], grid_s[min(k + 1, grid - 1)]
        best = minimize_scalar(
            lambda t, lam=lam: -primer_norm(t, lam),
            bounds=(lo, hi),
            method='bounded',
            options={'xatol': 1e-9 * (problem.tf_s - problem.t1_s)},
        )
        t_max, p_max = (
            (float(best.x), -float(best.fun))
            if -best.fun > norms[k]
            else (float(grid_s[k]), float(norms[k]))
        )
        history.append(PrimerIteration(np.array(dates), float(lam @ b), p_max, t_max))
        if p_max <= 1.0 + tolerance:
            break
        # Move the impulses to the primer's peaks that touch one, and add the new peak
        # (RDV-IND2's add-or-move step); the transfer's ends stay candidate dates.
        # Dates still touching one are kept too, so that each restricted problem is tighter
        # than the last and the cost decreases monotonically to the optimum.
        peaks = _touching_peaks(problem, grid_s, m_grid, lam, primer_norm)
        kept = [t for t in dates if primer_norm(t, lam) >= 1.0 - 1e-6]
        dates = sorted({problem.t1_s, problem.tf_s, *kept, *peaks, t_max})
    else:
        msg = f'rdv_ind2: the primer norm still peaks at {history[-1].max_primer:.6f} after {max_iterations} iterations'
        raise RuntimeError(msg)
    touching = [t for t in dates if primer_norm(t, lam) >= 1.0 - 1e-5]
    directions, mags, residual = _impulses_along_primer(touching, lam, b, m_at)
    # Polish: the optimal dates are the local maxima of the final primer norm that reach one
    # (the iteration may leave two dates straddling one flat peak). The problem restricted to
    # those peaks is solved once more; when its primer stays within 1 + 5·tolerance and its
    # impulses meet the boundary conditions at no higher cost, it is the plan.
    peaks = _touching_peaks(problem, grid_s, m_grid, lam, primer_norm)
    if peaks and len(peaks) < len(touching):
        polished = _restricted_dual(np.array([m_at(t) for t in peaks]), b, lam, bound)
        peak_max = float(np.linalg.norm(np.einsum('knm,n->km', m_grid, polished), axis=1).max())
        p_dirs, p_mags, p_res = _impulses_along_primer(peaks, polished, b, m_at)
        if (
            peak_max <= 1.0 + 5 * tolerance
            and p_res <= max(residual, 1e-6 * float(np.linalg.norm(b)))
            and p_mags.sum() <= mags.sum() * (1 + tolerance)
        ):
            lam, touching, directions, mags, residual = polished, peaks, p_dirs, p_mags, p_res
    dv = problem.full_dv(directions * mags[:, None])
    # what the impulses leave of the free-drift miss, in LVLH state units (m, m/s)
    columns = np.array([m_at(t) @ d for t, d in zip(touching, directions, strict=True)]).T
    miss = (columns @ mags - b) / scale
    keep = mags > 1e-9 * max(float(mags.max(initial=0.0)), 1e-300)
    plan = ImpulsePlan(
        np.array(touching)[keep],
        dv[keep],
        'rdv_ind2',
        {
            'iterations': len(history),
            'dual_cost': float(lam @ b),
            'max_primer': float(np.linalg.norm(np.einsum('knm,n->km', m_grid, lam), axis=1).max()),
            'nnls_residual': float(residual),
            'boundary_miss': float(np.max(np.abs(miss))),
        },
    )
    primer = np.einsum('knm,n->km', m_grid, lam)
    return PrimerSolution(plan, lam * scale, history, grid_s, primer)


__all__ = ['PrimerIteration', 'PrimerSolution', 'rdv_ind2']
