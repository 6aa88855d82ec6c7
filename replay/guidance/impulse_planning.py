"""Impulsive rendezvous transfers on the Yamanaka–Ankersen model (Kara-Zaitri ch. 5 and 7).

A ``TransferProblem`` fixes the target orbit, the two dates and the two relative states in
LVLH; an impulse Δv (LVLH, m/s) at date t changes the final state by M(t) Δv with
M(t) = Φ(t_f, t) B, B = [0; I]. Planners return an ``ImpulsePlan``:

- ``two_impulse``: the analytic solution Δv₁ = Φ₁₂⁻¹(r_f − Φ₁₁r₁ − Φ₁₂v₁), Δv_f = v_f − Φ₂₁r₁ −
  Φ₂₂(v₁ + Δv₁) (the sign the thesis's RDV-IND2 uses; its chapter-5 copy has a sign error).
- ``rdv_dir``: the direct method (RDV-DIR): impulses on a fixed date grid, minimum L1 cost (sum of
  the components' absolute values) as a linear program solved by HiGHS, with per-component
  bounds, an optional terminal box and its robust version for an ellipsoidal uncertainty of
  the initial state (tightened by the worst case: the sign correction of the notes, §10 P6).

Costs carry their norm: ``cost_l1`` = Σ Σ|Δv_j|, ``cost_l2`` = Σ ‖Δv‖₂ (the thesis's "Coût L1"
and "Coût L2"). ``in_plane`` problems use the LVLH x–z plane only, as chapter 8 does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from replay.guidance.relative_motion import TargetOrbit, ya_transition_lvlh

#: LVLH state rows and Δv components kept by in-plane problems: x, z / vx, vz.
IN_PLANE_STATE = np.array([0, 2, 3, 5])
IN_PLANE_DV = np.array([0, 2])


@dataclass(frozen=True)
class TransferProblem:
    """A fixed-time impulsive transfer between two relative states (LVLH, m and m/s).

    Attributes:
        orbit: The target's orbit; times are seconds from its reference epoch.
        t1_s: Start date, s.
        tf_s: End date, s.
        x1_lvlh: Initial relative state (6,).
        xf_lvlh: Final relative state (6,).
        in_plane: Restrict to the x–z plane (states [x, z, vx, vz], Δv [x, z]).
    """

    orbit: TargetOrbit
    t1_s: float
    tf_s: float
    x1_lvlh: NDArray[np.float64]
    xf_lvlh: NDArray[np.float64]
    in_plane: bool = True

    def __post_init__(self) -> None:
        if not self.tf_s > self.t1_s:
            msg = f'transfer: expected an end date after the start, found t1 = {self.t1_s} s, tf = {self.tf_s} s'
            raise ValueError(msg)

    @property
    def state_rows(self) -> NDArray[np.int64]:
        """The state components the problem constrains."""
        return IN_PLANE_STATE if self.in_plane else np.arange(6)

    @property
    def dv_axes(self) -> NDArray[np.int64]:
        """The LVLH Δv components the problem uses."""
        return IN_PLANE_DV if self.in_plane else np.arange(3)

    def transition(self, t_s: ArrayLike, t0_s: float | None = None) -> NDArray[np.float64]:
        """Φ(t, t₀) (K, 6, 6), t₀ = t1 by default."""
        return ya_transition_lvlh(self.orbit, t_s, self.t1_s if t0_s is None else t0_s)

    def impulse_effect(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """M(t) = Φ(t_f, t) B restricted to the problem's rows and Δv axes, (K, n, m)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        phi_f = self.transition([self.tf_s])[0]
        phi_t = self.transition(t)
        m = phi_f[None] @ np.linalg.inv(phi_t)  # Φ(tf, t) = Φ(tf, t1) Φ(t, t1)⁻¹
        return m[:, self.state_rows][:, :, 3 + self.dv_axes]

    def free_drift_miss(self) -> NDArray[np.float64]:
        """The miss b = x_f − Φ(t_f, t₁) x₁ on the problem's rows: what the impulses must supply."""
        phi = self.transition([self.tf_s])[0]
        return (self.xf_lvlh - phi @ self.x1_lvlh)[self.state_rows]

    def full_dv(self, dv: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δv (K, m) on the problem's axes → LVLH (K, 3)."""
        out = np.zeros((dv.shape[0], 3))
        out[:, self.dv_axes] = dv
        return out


@dataclass(frozen=True)
class ImpulsePlan:
    """Impulses of a transfer.

    Attributes:
        t_s: Dates, s (from the orbit's reference epoch).
        dv_lvlh: Δv in LVLH, (N, 3) m/s.
        method: The planner.
        notes: Solver status and diagnostics.
    """

    t_s: NDArray[np.float64]
    dv_lvlh: NDArray[np.float64]
    method: str
    notes: dict = field(default_factory=dict)

    @property
    def cost_l1(self) -> float:
        """Σ over impulses of the components' absolute values, m/s."""
        return float(np.abs(self.dv_lvlh).sum())

    @property
    def cost_l2(self) -> float:
        """Σ over impulses of ‖Δv‖₂, m/s."""
        return float(np.linalg.norm(self.dv_lvlh, axis=1).sum())

    def significant(self, fraction: float = 1e-3) -> ImpulsePlan:
        """The impulses above ``fraction`` of the largest (a grid LP leaves exact zeros elsewhere)."""
        mag = np.linalg.norm(self.dv_lvlh, axis=1)
        keep = mag > fraction * max(float(mag.max(initial=0.0)), 1e-300)
        return ImpulsePlan(self.t_s[keep], self.dv_lvlh[keep], self.method, dict(self.notes))

    def final_state(self, problem: TransferProblem) -> NDArray[np.float64]:
        """The LVLH state at t_f this plan reaches under the linear model."""
        x = problem.transition([problem.tf_s])[0] @ problem.x1_lvlh
        for t, dv in zip(self.t_s, self.dv_lvlh, strict=True):
            phi = problem.transition([problem.tf_s], float(t))[0]
            x = x + phi[:, 3:] @ dv
        return x


def two_impulse(problem: TransferProblem) -> ImpulsePlan:
    """The analytic two-impulse transfer (impulses at t₁ and t_f).

    Raises:
        ValueError: When Φ₁₂(t_f, t₁) is singular (e.g. e = 0 over whole periods) and the
            boundary conditions are not reachable with two impulses.
    """
    phi = problem.transition([problem.tf_s])[0]
    pos = np.array([0, 1, 2]) if not problem.in_plane else np.array([0, 2])
    vel = pos + 3
    p11, p12 = phi[np.ix_(pos, pos)], phi[np.ix_(pos, vel)]
    p21, p22 = phi[np.ix_(vel, pos)], phi[np.ix_(vel, vel)]
    r1, v1 = problem.x1_lvlh[pos], problem.x1_lvlh[vel]
    rf, vf = problem.xf_lvlh[pos], problem.xf_lvlh[vel]
    rhs = rf - p11 @ r1 - p12 @ v1
    dv1, *_ = np.linalg.lstsq(p12, rhs, rcond=None)
    if np.linalg.norm(p12 @ dv1 - rhs) > 1e-9 * max(1.0, float(np.linalg.norm(rhs))):
        msg = 'two-impulse transfer: Φ12(tf, t1) is singular and the final position is not reachable with two impulses'
        raise ValueError(msg)
    dvf = vf - p21 @ r1 - p22 @ (v1 + dv1)
    dv = problem.full_dv(np.array([dv1, dvf]))
    return ImpulsePlan(
        np.array([problem.t1_s, problem.tf_s]),
        dv,
        'two_impulse',
        {'condition_phi12': float(np.linalg.cond(p12))},
    )


def rdv_dir(
    problem: TransferProblem,
    n_impulses: int,
    *,
    dates_s: ArrayLike | None = None,
    max_dv_component: float | ArrayLike | None = None,
    terminal_box: ArrayLike | None = None,
    initial_uncertainty: ArrayLike | None = None,
) -> ImpulsePlan:
    """RDV-DIR: minimum-L1 impulses on a date grid, as a linear program (HiGHS).

    Args:
        problem: The transfer.
        n_impulses: N dates equally spaced over [t₁, t_f], both ends included.
        dates_s: Explicit dates instead of the even grid.
        max_dv_component: Bound on each Δv component, per date or one for all, m/s.
        terminal_box: Half-widths of the box around x_f the final state must lie in, on the
            problem's rows (m, m/s); ``None`` for the exact final state.
        initial_uncertainty: P_u, the initial state's uncertainty ellipsoid x₁ = x₁⁰ + P_u u,
            ‖u‖ ≤ 1: a (n,) vector of semi-axes (diagonal) or an (n, n) matrix on the problem's
            rows. Needs ``terminal_box``; every state of the ellipsoid then arrives in the box.

    Returns:
        The plan on the grid (zeros where no impulse is needed); ``notes`` has the LP status.
    """
    t = (
        np.linspace(problem.t1_s, problem.tf_s, n_impulses)
        if dates_s is None
        else np.asarray(dates_s, dtype=np.float64)
    )
    m_eff = problem.impulse_effect(t)  # (N, n, m)
    n_rows, m = m_eff.shape[1], m_eff.shape[2]
    a_dv = np.concatenate(list(m_eff), axis=1)  # (n, N m)
    k = a_dv.shape[1]
    b = problem.free_drift_miss()
    # Variables [Z, ΔV]: minimize Σ Z with −Z ≤ ΔV ≤ Z.
    cost = np.concatenate([np.ones(k), np.zeros(k)])
    eye = np.eye(k)
    a_ub = [np.hstack([-eye, eye]), np.hstack([-eye, -eye])]
    b_ub = [np.zeros(k), np.zeros(k)]
    bounds = [(0, None)] * k + [(None, None)] * k
    if max_dv_component is not None:
        cap = np.broadcast_to(np.asarray(max_dv_component, dtype=np.float64), (t.size,))
        bounds = [(0, float(c)) for c in np.repeat(cap, m)] + [
            (-float(c), float(c)) for c in np.repeat(cap, m)
        ]
    a_eq = b_eq = None
    if terminal_box is None:
        if initial_uncertainty is not None:
            msg = 'rdv_dir: an initial uncertainty needs a terminal box to arrive in'
            raise ValueError(msg)
        a_eq = np.hstack([np.zeros((n_rows, k)), a_dv])
        b_eq = b
    else:
        box = np.broadcast_to(np.asarray(terminal_box, dtype=np.float64), (n_rows,))
        # x(tf) − x_f = A ΔV − b, within ±box (minus the worst case of the uncertainty).
        margin = np.zeros(n_rows)
        if initial_uncertainty is not None:
            pu = np.asarray(initial_uncertainty, dtype=np.float64)
            pu = np.diag(pu) if pu.ndim == 1 else pu
            phi = problem.transition([problem.tf_s])[0][
                np.ix_(problem.state_rows, problem.state_rows)
            ]
            # Row i of ±(Φ P_u u) reaches ‖(Φ P_u)_i‖₂ at worst over ‖u‖ ≤ 1.
            margin = np.linalg.norm(phi @ pu, axis=1)
        if np.any(margin >= box):
            msg = f'rdv_dir: the initial uncertainty alone exceeds the terminal box on rows {np.flatnonzero(margin >= box).tolist()}'
            raise ValueError(msg)
        a_ub += [
            np.hstack([np.zeros((n_rows, k)), a_dv]),
            np.hstack([np.zeros((n_rows, k)), -a_dv]),
        ]
        b_ub += [b + box - margin, -(b - box + margin)]
    res = linprog(
        cost,
        A_ub=np.vstack(a_ub),
        b_ub=np.concatenate(b_ub),
        A_eq=a_eq,
        b_eq=b_eq,
        bounds=bounds,
        method='highs',
    )
    notes = {'status': int(res.status), 'message': str(res.message), 'dates': int(t.size)}
    if res.status != 0:
        msg = f'rdv_dir: the linear program has no solution ({res.message})'
        raise ValueError(msg)
    dv = res.x[k:].reshape(t.size, m)
    dv[np.abs(dv) < 1e-12 * max(1.0, float(np.abs(dv).max()))] = 0.0
    notes['iterations'] = int(getattr(res, 'nit', -1))
    return ImpulsePlan(t, problem.full_dv(dv), 'rdv_dir', notes)


__all__ = [
    'IN_PLANE_DV',
    'IN_PLANE_STATE',
    'ImpulsePlan',
    'TransferProblem',
    'rdv_dir',
    'two_impulse',
]
