"""The validation cases of Kara-Zaitri's chapter 8, as the notes give them (in-plane LVLH)."""

from __future__ import annotations

import numpy as np

from replay.guidance.impulse_planning import TransferProblem
from replay.guidance.relative_motion import TargetOrbit

#: μ of the thesis (L607), m³/s².
MU_THESIS = 3.986e14


def tschauner_hempel_rhs(orbit: TargetOrbit):
    """The linearized relative motion in LVLH with time as variable (an independent check of
    the transition matrices): d/dt [x, y, z, vx, vy, vz] from the target's r, ν̇, ν̈."""

    def rhs(time_s, y):
        r, nd, ndd = (float(v[()]) for v in orbit.radius_and_rates(time_s))
        k = orbit.mu / r**3
        x, yy, z, vx, vy, vz = y
        return [
            vx,
            vy,
            vz,
            2 * nd * vz + ndd * z + (nd**2 - k) * x,
            -k * yy,
            -2 * nd * vx - ndd * x + (nd**2 + 2 * k) * z,
        ]

    return rhs


def lvlh(x: float, z: float, vx: float, vz: float) -> np.ndarray:
    """An in-plane LVLH state [x, 0, z, vx, 0, vz] (m, m/s)."""
    return np.array([x, 0.0, z, vx, 0.0, vz])


def carter(case: str) -> TransferProblem:
    """Carter's examples, normalized (n = 1, dates = true anomaly, e = 0, one period)."""
    x1, xf = {
        'A': (lvlh(1, 0, 0, 0), lvlh(0, 0, 0, 0.427)),
        'B': (lvlh(0, 1, 0, 0), lvlh(0, 0, 0, 0)),
        'C': (lvlh(1, 0, 0, 0), lvlh(0, 0, 0, 0)),
    }[case]
    return TransferProblem(TargetOrbit(1.0, 0.0, 0.0, mu=1.0), 0.0, 2 * np.pi, x1, xf)


def atv() -> TransferProblem:
    """ATV homing (Table 8.7): a 6763 km, e 0.0052, ν₁ = 0, t₁ = 7 s, t_f = 2707 s."""
    return TransferProblem(
        TargetOrbit(6763e3, 0.0052, 0.0, MU_THESIS),
        7.0,
        2707.0,
        lvlh(-30e3, 5e3, 8.51, 0.0),
        lvlh(-3.5e3, -0.1e3, 0.0, 0.0),
    )


def prisma(which: str) -> TransferProblem:
    """PRISMA A (12 periods, 70107 s) and B (64620 s): a 7011 km, e 0.004."""
    tf = {'A': 70107.0, 'B': 64620.0}[which]
    return TransferProblem(
        TargetOrbit(7011e3, 0.004, 0.0, MU_THESIS),
        0.0,
        tf,
        lvlh(-10e3, 0, 0, 0),
        lvlh(-0.1e3, 0, 0, 0),
    )


def simbol_x() -> TransferProblem:
    """SIMBOL-X (Table 8.13): e ≈ 0.8, ν₁ = 135°."""
    return TransferProblem(
        TargetOrbit(106246.9753e3, 0.798788, np.radians(135.0), MU_THESIS),
        0.0,
        50000.0,
        lvlh(-18.309e3, 23.764e3, 0.0542, 0.0418),
        lvlh(-0.335e3, 0.371e3, -0.0015, -0.0014),
    )
