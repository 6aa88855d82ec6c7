"""Rigid-body attitude dynamics under torques, integrated with scipy (DOP853).

State: the attitude ``body_from_gcrf`` as a quaternion (scalar last) and the body rate ω
(rad/s, body axes). Equations: Euler's I ω̇ + ω ∧ (I ω) = N, and q̇ = −½ (ω, 0) ⊗ q. The
quaternion is renormalized at each output; tolerances are rtol = 1e-12, atol = 1e-14 by default
(stated in ``Propagation.notes``).

Torques are callables ``torque(t_s, q_xyzw, omega_body, context) → N`` (N·m, body axes):

- ``ConstantTorque`` and ``HarmonicTorque`` (a body-fixed amplitude × cos(ωt + φ));
- ``GyroscopicTorque``: the reaction of wheels of body-fixed momentum h, −ω ∧ h;
- ``GravityGradientTorque``: (3μ/R⁵) R ∧ (I R), R the satellite→Earth vector in body axes;
- ``FourierSunTorque``: a solar-radiation torque given as Fourier series, per body axis, of the
  Sun's azimuth s about body z (the Hipparcos model: the torque depends on the rotation angle
  relative to the Sun only, Bois §2.1).

Gas-jet impulses are rate jumps Δω (body axes) at given epochs; the integration restarts at
each one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from replay.prediction.attitude_provider import (
    AttitudeState,
    make_continuous_nan,
    quaternion_derivative,
)
from sensors.ephemerides import sun_position_gcrf
from sensors.orbit import MU_EARTH, OrbitSource
from sensors.quaternions import rotate_xyzw

Torque = Callable[[float, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class ConstantTorque:
    """A body-fixed constant torque, N·m."""

    torque_body: tuple[float, float, float]

    def __call__(self, t_s, q, w):  # noqa: D102
        return np.asarray(self.torque_body, float)


@dataclass(frozen=True)
class HarmonicTorque:
    """amplitude_body · cos(angular_frequency · t + phase), N·m."""

    amplitude_body: tuple[float, float, float]
    angular_frequency_rad_s: float
    phase_rad: float = 0.0

    def __call__(self, t_s, q, w):  # noqa: D102
        return np.asarray(self.amplitude_body, float) * np.cos(
            self.angular_frequency_rad_s * t_s + self.phase_rad
        )


@dataclass(frozen=True)
class GyroscopicTorque:
    """Reaction of body-fixed wheel momentum h (N·m·s): −ω ∧ h."""

    momentum_body: tuple[float, float, float]

    def __call__(self, t_s, q, w):  # noqa: D102
        return -np.cross(w, np.asarray(self.momentum_body, float))


@dataclass(frozen=True)
class GravityGradientTorque:
    """(3μ/R⁵) R ∧ (I R), with R the satellite→Earth vector in body axes (Bois eq. 13)."""

    inertia: NDArray[np.float64]
    orbit: OrbitSource
    t0_ns: int
    mu: float = MU_EARTH

    def __call__(self, t_s, q, w):  # noqa: D102
        r, _ = self.orbit.state_gcrf(np.array([self.t0_ns + round(t_s * 1e9)]))
        rb = rotate_xyzw(q, -r[0])
        rn = np.linalg.norm(rb)
        return 3 * self.mu / rn**5 * np.cross(rb, self.inertia @ rb)


@dataclass(frozen=True)
class FourierSunTorque:
    """Torque as Fourier series of the Sun's azimuth about body z, N·m.

    ``coefficients[axis] = (constant, [(k, sin_k, cos_k), …])``: N_axis = c + Σ sᵢ sin(k s) +
    cᵢ cos(k s), with s = atan2(S_y, S_x) of the Sun direction S in body axes. The Sun is
    taken at ``t0_ns`` (fixed over an arc), or from ``sun_direction_gcrf`` when given.
    """

    coefficients: tuple
    t0_ns: int
    sun_direction_gcrf: tuple[float, float, float] | None = None

    def __call__(self, t_s, q, w):  # noqa: D102
        sun = (
            np.asarray(self.sun_direction_gcrf, float)
            if self.sun_direction_gcrf is not None
            else sun_position_gcrf(np.array([self.t0_ns]))[0]
        )
        sb = rotate_xyzw(q, sun)
        s = np.arctan2(sb[1], sb[0])
        out = np.zeros(3)
        for axis, (const, terms) in enumerate(self.coefficients):
            out[axis] = const + sum(a * np.sin(k * s) + b * np.cos(k * s) for k, a, b in terms)
        return out


@dataclass(frozen=True)
class Propagation(AttitudeState):
    """A propagated attitude (an ``AttitudeState``) and how it was obtained.

    Attributes:
        notes: Integrator, tolerances, function evaluations.
    """

    notes: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RigidBody:
    """Inertia (3, 3) kg·m² in body axes, and the torques acting on the body."""

    inertia: NDArray[np.float64]
    torques: Sequence[Torque] = ()

    def derivative(self, t_s: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """d/dt of [q (4), ω (3)]."""
        q, w = y[:4], y[4:]
        torque = np.zeros(3)
        for f in self.torques:
            torque = torque + f(t_s, q, w)
        wdot = np.linalg.solve(self.inertia, torque - np.cross(w, self.inertia @ w))
        return np.concatenate([quaternion_derivative(q[None], w[None])[0], wdot])

    def propagate(
        self,
        t0_ns: int,
        q0_xyzw: ArrayLike,
        omega0_body: ArrayLike,
        t_ns: ArrayLike,
        *,
        jets: Sequence[tuple[int, ArrayLike]] = (),
        rtol: float = 1e-12,
        atol: float = 1e-14,
    ) -> Propagation:
        """Propagate from (q₀, ω₀) at t₀ to the epochs t (≥ t₀), with rate jumps at jet epochs.

        Args:
            t0_ns: Initial epoch, UTC int64 ns.
            q0_xyzw: Initial ``body_from_gcrf`` quaternion.
            omega0_body: Initial body rate, rad/s.
            t_ns: Output epochs, increasing, ≥ t₀.
            jets: (epoch ns, Δω body rad/s) gas-jet impulses.
            rtol: Relative tolerance of DOP853.
            atol: Absolute tolerance.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        ts = (t - t0_ns) * 1e-9
        y = np.concatenate([np.asarray(q0_xyzw, float), np.asarray(omega0_body, float)])
        jets = sorted((int(j[0]), np.asarray(j[1], float)) for j in jets)
        bounds = (
            [0.0] + [(j - t0_ns) * 1e-9 for j, _ in jets if t0_ns < j < t[-1]] + [float(ts[-1])]
        )
        out = np.full((t.size, 7), np.nan)
        nfev = 0
        for k in range(len(bounds) - 1):
            a, b = bounds[k], bounds[k + 1]
            if k > 0:
                y[4:] += jets[k - 1][1]
            last = k == len(bounds) - 2
            inside = (ts >= a) & ((ts < b) | last)
            wanted = ts[inside]
            evals = wanted if wanted.size and wanted[-1] >= b else np.append(wanted, b)
            sol = solve_ivp(
                self.derivative, (a, b), y, method='DOP853', rtol=rtol, atol=atol, t_eval=evals
            )
            if not sol.success:
                msg = f'attitude propagation failed between {a} s and {b} s: {sol.message}'
                raise RuntimeError(msg)
            nfev += sol.nfev
            out[inside] = sol.y.T[: int(inside.sum())]
            y = sol.y[:, -1].copy()
            y[:4] /= np.linalg.norm(y[:4])
        q = out[:, :4] / np.linalg.norm(out[:, :4], axis=1, keepdims=True)
        return Propagation(
            t,
            make_continuous_nan(q),
            out[:, 4:],
            {'method': 'DOP853', 'rtol': rtol, 'atol': atol, 'nfev': nfev},
        )


@dataclass(frozen=True)
class DynamicsAttitude:
    """A dynamics propagation as a prediction provider.

    ``attitude(t_ns)`` integrates from the initial state; epochs before ``t0_ns`` are not
    propagated backwards (NaN).
    """

    body: RigidBody
    t0_ns: int
    q0_xyzw: tuple[float, float, float, float]
    omega0_body: tuple[float, float, float]
    jets: tuple[tuple[int, tuple[float, float, float]], ...] = ()

    def attitude(self, t_ns: ArrayLike) -> AttitudeState:  # noqa: D102
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        q = np.full((t.size, 4), np.nan)
        w = np.full((t.size, 3), np.nan)
        ahead = np.flatnonzero(t >= self.t0_ns)
        if ahead.size:
            order = ahead[np.argsort(t[ahead], kind='stable')]
            prop = self.body.propagate(
                self.t0_ns, self.q0_xyzw, self.omega0_body, t[order], jets=self.jets
            )
            q[order], w[order] = prop.body_from_gcrf_xyzw, prop.omega_body
        return AttitudeState(t, make_continuous_nan(q), w)


__all__ = [
    'ConstantTorque',
    'DynamicsAttitude',
    'FourierSunTorque',
    'GravityGradientTorque',
    'GyroscopicTorque',
    'HarmonicTorque',
    'Propagation',
    'RigidBody',
    'Torque',
]
