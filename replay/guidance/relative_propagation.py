"""Non-linear reference for relative motion: both spacecraft propagated in GCRF.

Two-body plus J2 (and, optionally, drag in an exponential atmosphere), integrated with scipy's
DOP853 (rtol 1e-12, atol 1e-6 m); impulses are velocity jumps of the chaser given in the
target's LVLH frame at their epochs. This is what a linear plan is checked against when the
linear model drifts (low orbits, long transfers).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from replay.guidance.relative_motion import (
    TargetOrbit,
    chaser_state_gcrf,
    lvlh_axes_gcrf,
    mean_from_true_anomaly,
    relative_state_lvlh,
)
from sensors.orbit import J2_EARTH, R_EARTH, state_from_elements, two_body_j2_acceleration


@dataclass(frozen=True)
class Drag:
    """Drag in an exponential atmosphere: a = −½ ρ(h) (Cd A/m) |v| v (atmosphere at rest).

    Attributes:
        ballistic_target_m2_kg: Cd·A/m of the target, m²/kg.
        ballistic_chaser_m2_kg: Cd·A/m of the chaser, m²/kg.
        rho0_kg_m3: Density at ``h0_m``.
        h0_m: Reference altitude.
        scale_height_m: Scale height.
    """

    ballistic_target_m2_kg: float
    ballistic_chaser_m2_kg: float
    rho0_kg_m3: float = 3.0e-12
    h0_m: float = 400e3
    scale_height_m: float = 60e3

    def acceleration(
        self, r: NDArray[np.float64], v: NDArray[np.float64], beta: float
    ) -> NDArray[np.float64]:
        """Drag acceleration, m/s², at GCRF position r and velocity v for Cd·A/m = beta."""
        h = np.linalg.norm(r) - R_EARTH
        rho = self.rho0_kg_m3 * np.exp(-(h - self.h0_m) / self.scale_height_m)
        return -0.5 * rho * beta * np.linalg.norm(v) * v


def target_state_gcrf(
    orbit: TargetOrbit,
    inclination_rad: float = np.radians(52.0),
    raan_rad: float = 0.0,
    arg_perigee_rad: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The target's GCRF position and velocity at time 0 (true anomaly ν₀)."""
    m0 = float(mean_from_true_anomaly(orbit.nu0_rad, orbit.e))
    return state_from_elements(
        orbit.a_m, orbit.e, inclination_rad, raan_rad, arg_perigee_rad, m0, mu=orbit.mu
    )


def propagate_relative(
    r_target: ArrayLike,
    v_target: ArrayLike,
    state_lvlh: ArrayLike,
    t_s: ArrayLike,
    *,
    impulses_t_s: ArrayLike = (),
    impulses_dv_lvlh: ArrayLike = (),
    mu: float,
    j2: float = J2_EARTH,
    drag: Drag | None = None,
) -> NDArray[np.float64]:
    """Relative LVLH states of the chaser at times t (s from the initial state), non-linear.

    Args:
        r_target: Target position at t = 0, GCRF, m.
        v_target: Target velocity at t = 0, GCRF, m/s.
        state_lvlh: Chaser relative state at t = 0, LVLH, (6,).
        t_s: Output times, s, increasing, ≥ 0.
        impulses_t_s: Epochs of the chaser's impulses, s.
        impulses_dv_lvlh: Their Δv in the target's LVLH frame at the impulse, (K, 3) m/s.
        mu: Gravitational parameter.
        j2: J2 (0 for two-body only).
        drag: Optional drag model.

    Returns:
        (N, 6) relative states (the rotating-frame velocity of two-body+J2 motion).
    """
    rt, vt = np.asarray(r_target, float), np.asarray(v_target, float)
    rc, vc = chaser_state_gcrf(rt, vt, state_lvlh)
    t = np.asarray(t_s, dtype=np.float64)
    imp_t = np.asarray(impulses_t_s, dtype=np.float64)
    imp_dv = np.asarray(impulses_dv_lvlh, dtype=np.float64).reshape(-1, 3)

    def rhs(_, y):
        r1, v1, r2, v2 = y[:3], y[3:6], y[6:9], y[9:]
        a1 = two_body_j2_acceleration(r1, mu=mu, j2=j2)
        a2 = two_body_j2_acceleration(r2, mu=mu, j2=j2)
        if drag is not None:
            a1 = a1 + drag.acceleration(r1, v1, drag.ballistic_target_m2_kg)
            a2 = a2 + drag.acceleration(r2, v2, drag.ballistic_chaser_m2_kg)
        return np.concatenate([v1, a1, v2, a2])

    y = np.concatenate([rt, vt, rc, vc])
    out = np.empty((t.size, 12))
    bounds = np.unique(np.concatenate([[0.0], imp_t[(imp_t > 0) & (imp_t < t[-1])], [t[-1]]]))
    for a, b in itertools.pairwise(bounds):
        for k in np.flatnonzero(np.isclose(imp_t, a, atol=1e-9)):
            axes = lvlh_axes_gcrf(y[:3], y[3:6])
            y[9:] += axes.T @ imp_dv[k]
        # Output times of this arc (those at an impulse epoch belong to the arc after it).
        inside = (t >= a) & ((t < b) | (b == bounds[-1]))
        wanted = t[inside]
        ends_on_b = wanted.size > 0 and wanted[-1] >= b
        evals = wanted if ends_on_b else np.append(wanted, b)
        sol = solve_ivp(rhs, (a, b), y, method='DOP853', rtol=1e-12, atol=1e-6, t_eval=evals)
        if not sol.success:
            msg = f'relative propagation failed between {a} s and {b} s: {sol.message}'
            raise RuntimeError(msg)
        out[inside] = sol.y.T[: wanted.size]
        y = sol.y[:, -1].copy()
    return relative_state_lvlh(out[:, :3], out[:, 3:6], out[:, 6:9], out[:, 9:])


__all__ = ['Drag', 'propagate_relative', 'target_state_gcrf']
