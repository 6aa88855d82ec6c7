"""One epoch's three setpoints as the resolver takes them, and their residuals (§5).

A geometric setpoint is a cone: an inertial target seen at a half-angle from a satellite axis
(``Geometric``); a kinematic one a rate about a satellite axis over the step from the previous
epoch (``Kinematic``), whose state (``PreviousState``) the choice among solutions also starts
from. ``residuals`` measures how far candidate attitudes are from each; ``Solution`` is what the
resolver answers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from reconstruct.status import SolutionStatus
from sensors.setpoints import GeometricSetpoint, KinematicSetpoint

#: Accepts candidate attitudes (body_from_gcrf, (K,)) → mask (K,): fields of view, half-planes.
Acceptor = Callable[[Rotation], NDArray[np.bool_]]


@dataclass(frozen=True)
class Geometric:
    """One epoch of a geometric setpoint: target (GCRF unit), axis (satellite unit), half-angle.

    ``threshold`` (rad) is the zero finding's convergence on this setpoint's residual, the
    notes' tenth of the sensor's precision (1e-7 rad by default): it decides which zeros are
    found and accepted (a candidate must meet every setpoint to 10× its threshold). It does not
    limit the solution's accuracy: every candidate is then polished by Newton steps on the
    three residuals (``polish``), to about 1e-12 rad where the cones cross cleanly (measured
    on 100 random triples against an independent scan, worst 1.2e-12 rad; at the threshold
    alone, 1.9e-8 rad from the truth and residuals of 4e-9).
    """

    target_gcrf: NDArray[np.float64]
    axis_body: NDArray[np.float64]
    half_angle: float
    threshold: float = 1e-7
    accept: Acceptor | None = None
    sector_body: NDArray[np.float64] | None = None

    @classmethod
    def from_setpoint(
        cls, sp: GeometricSetpoint, i: int, threshold: float = 1e-7, accept: Acceptor | None = None
    ) -> Geometric:
        """Row i of a vectorized setpoint."""
        sector = None if sp.sector_body is None else sp.sector_body[i]
        return cls(
            sp.target_gcrf[i], sp.axis_body[i], float(sp.half_angle[i]), threshold, accept, sector
        )

    def residual(self, attitude: Rotation) -> NDArray[np.float64]:
        """Angle from the cone, radians, at each candidate attitude."""
        seen = attitude.apply(self.target_gcrf)
        seen = np.atleast_2d(seen)
        c = np.clip(seen @ self.axis_body, -1.0, 1.0)
        return np.arccos(c) - self.half_angle


@dataclass(frozen=True)
class Kinematic:
    """One epoch of a rate setpoint: Ω · axis_body = rate (rad/s) over the step.

    ``threshold`` (rad/s) plays the part of ``Geometric.threshold`` for the rate.
    """

    axis_body: NDArray[np.float64]
    rate: float
    threshold: float = 1e-9

    @classmethod
    def from_setpoint(cls, sp: KinematicSetpoint, i: int, threshold: float = 1e-9) -> Kinematic:
        """Row i of a vectorized setpoint."""
        return cls(sp.axis_body[i], float(sp.rate[i]), threshold)


Setpoint = Geometric | Kinematic


@dataclass(frozen=True)
class PreviousState:
    """The state the kinematic setpoints and the choice among solutions start from.

    Attributes:
        body_from_gcrf: Attitude at the previous epoch.
        omega_body: Mean rotation vector over the previous step, satellite frame, rad/s.
        h: Time from the previous epoch to this one, seconds (negative backward).
    """

    body_from_gcrf: Rotation
    omega_body: NDArray[np.float64]
    h: float

    @property
    def extrapolated(self) -> Rotation:
        """The previous attitude carried on by its rotation: exp(−Ω h) · Q."""
        return Rotation.from_rotvec(-self.omega_body * self.h) * self.body_from_gcrf


@dataclass
class Solution:
    """The outcome at one epoch.

    Attributes:
        status: What happened.
        body_from_gcrf: The chosen attitude (``None`` when there is none).
        omega_body: Mean rotation vector since the previous epoch (NaN without a previous state).
        residuals: Error of each setpoint at the chosen attitude (rad, or rad/s for rates).
        candidates: Every accepted solution (the chosen one first).
        rejected: Solutions dropped by an ``accept`` callback.
        reason: A sentence for the non-solved statuses.
    """

    status: SolutionStatus
    body_from_gcrf: Rotation | None = None
    omega_body: NDArray[np.float64] = field(default_factory=lambda: np.full(3, np.nan))
    residuals: NDArray[np.float64] = field(default_factory=lambda: np.full(3, np.nan))
    candidates: list[Rotation] = field(default_factory=list)
    rejected: int = 0
    reason: str = ''


def step_omega(prev: PreviousState, attitude: Rotation) -> NDArray[np.float64]:
    """Mean rotation vector over the step that takes the previous attitude to ``attitude``."""
    # gcrf_from_body(t + h) = gcrf_from_body(t) · exp(Ω h) ⇒ exp(Ω h) = Q_prev · Q⁻¹
    return (prev.body_from_gcrf * attitude.inv()).as_rotvec() / prev.h


def residuals(
    setpoints: Sequence[Setpoint], attitude: Rotation, prev: PreviousState | None
) -> NDArray[np.float64]:
    """(K, 3) residuals of the three setpoints at K candidate attitudes."""
    cols = []
    for sp in setpoints:
        if isinstance(sp, Geometric):
            cols.append(sp.residual(attitude))
        else:
            if prev is None:
                cols.append(np.full(len(attitude) if not attitude.single else 1, np.nan))
                continue
            omega = np.atleast_2d(step_omega(prev, attitude))
            cols.append(omega @ sp.axis_body - sp.rate)
    return np.column_stack(cols)


__all__ = [
    'Acceptor', 'Geometric', 'Kinematic', 'PreviousState', 'Setpoint', 'Solution', 'residuals',
    'step_omega',
]  # fmt: skip
