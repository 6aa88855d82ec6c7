"""Slews between two attitudes: eigenaxis rest-to-rest (bang-coast-bang) and a smooth cubic.

**Bang-coast-bang** (``BangCoastBang``): the time-optimal rest-to-rest rotation through an angle
φ under a rate limit ω̂ and an acceleration limit α̂ about a fixed axis: accelerate at α̂,
coast at ω̂, brake at α̂. With φ ≥ ω̂²/α̂ the profile reaches the rate limit (t_a = ω̂/α̂,
coast t_c = φ/ω̂ − ω̂/α̂); below, it is triangular (t_a = √(φ/α̂), peak rate α̂ t_a). Its
duration T = 2 t_a + t_c is the minimum for the limits.

**Eigenaxis slew** (``EigenaxisSlew``): from ``body_from_gcrf`` R₀ to R₁ about the eigenaxis u of
D = R₁ R₀⁻¹ (rotation vector φ u), R(t) = exp(θ(t) [u]×) R₀, so that with Ṙ = −[ω]× R the body
rate is ω = −θ̇ u (u is the same in every intermediate body frame).

**Smooth slew** (``SmoothSlew``): R(t) = exp([r(t)]×) R₀ with r a cubic Hermite of the rotation
vector, r(0) = 0, r(T) = φ u, and end derivatives from the end rates through the left Jacobian
of SO(3): d/dt exp([r]×) = [J(r) ṙ]× exp([r]×), so ω = −J(r) ṙ and ṙ = −J(r)⁻¹ ω. It matches
both ends' attitude and rate (a leg that moves, such as nadir pointing, has a rate at its ends).

Attitudes are ``body_from_gcrf`` scalar-last quaternions, rates in body axes, rad/s; times s
from the slew's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class BangCoastBang:
    """The time-optimal rest-to-rest angle profile (see the module).

    Attributes:
        angle: φ, rad (≥ 0).
        max_rate: ω̂, rad/s.
        max_accel: α̂, rad/s².
    """

    angle: float
    max_rate: float
    max_accel: float

    @property
    def accel_time(self) -> float:
        """t_a, s."""
        return min(self.max_rate / self.max_accel, np.sqrt(self.angle / self.max_accel))

    @property
    def coast_time(self) -> float:
        """t_c, s (0 for a triangular profile)."""
        ta = self.accel_time
        return max(self.angle - self.max_accel * ta**2, 0.0) / self.max_rate

    @property
    def duration(self) -> float:
        """T = 2 t_a + t_c, s: the minimum for the limits."""
        return 2 * self.accel_time + self.coast_time

    def __call__(self, t: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """θ, θ̇, θ̈ at times ``t`` (s from the start; held at 0 before, φ after)."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        a, ta, T = self.max_accel, self.accel_time, self.duration
        peak = a * ta
        rising, falling = t < ta, t > T - ta
        theta = np.where(
            rising, 0.5 * a * t**2,
            np.where(falling, self.angle - 0.5 * a * (T - t) ** 2, 0.5 * a * ta**2 + peak * (t - ta)),
        )  # fmt: skip
        rate = np.where(rising, a * t, np.where(falling, a * (T - t), peak))
        accel = np.where(rising, a, np.where(falling, -a, 0.0))
        return theta, rate, accel


def _delta(
    q0: NDArray[np.float64], q1: NDArray[np.float64]
) -> tuple[Rotation, NDArray[np.float64]]:
    r0 = Rotation.from_quat(q0)
    return r0, (Rotation.from_quat(q1) * r0.inv()).as_rotvec()


@dataclass(frozen=True)
class EigenaxisSlew:
    """A rest-to-rest slew from ``q0`` to ``q1`` about their eigenaxis, bang-coast-bang."""

    q0: NDArray[np.float64]
    q1: NDArray[np.float64]
    max_rate: float
    max_accel: float

    @property
    def profile(self) -> BangCoastBang:
        """The angle profile through the slew's angle."""
        return BangCoastBang(
            float(np.linalg.norm(_delta(self.q0, self.q1)[1])), self.max_rate, self.max_accel
        )

    @property
    def duration(self) -> float:
        """The slew's duration, s."""
        return self.profile.duration

    def __call__(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``body_from_gcrf`` quaternions (N, 4) and body rates (N, 3) at ``t`` s from the start."""
        r0, rho = _delta(self.q0, self.q1)
        phi = float(np.linalg.norm(rho))
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if phi == 0.0:
            return np.tile(r0.as_quat(), (t.size, 1)), np.zeros((t.size, 3))
        u = rho / phi
        theta, rate, _ = self.profile(t)
        q = (Rotation.from_rotvec(theta[:, None] * u) * r0).as_quat()
        return q, -rate[:, None] * u


def left_jacobian(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """J(r) of SO(3) for rotation vectors r (N, 3): d/dt exp([r]×) = [J(r) ṙ]× exp([r]×)."""
    r = np.atleast_2d(r)
    theta = np.linalg.norm(r, axis=1)
    k = np.zeros((r.shape[0], 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    # series below 1e-6 rad: (1 − cos θ)/θ² → 1/2 − θ²/24, (θ − sin θ)/θ³ → 1/6 − θ²/120
    a = np.where(small, 0.5 - theta**2 / 24, (1 - np.cos(th)) / th**2)
    b = np.where(small, 1 / 6 - theta**2 / 120, (th - np.sin(th)) / th**3)
    return np.eye(3) + a[:, None, None] * k + b[:, None, None] * (k @ k)


@dataclass(frozen=True)
class SmoothSlew:
    """A slew from (``q0``, ``omega0``) to (``q1``, ``omega1``) over ``duration`` s, cubic in r."""

    q0: NDArray[np.float64]
    q1: NDArray[np.float64]
    omega0: NDArray[np.float64]
    omega1: NDArray[np.float64]
    duration: float

    def _coefficients(self) -> tuple[Rotation, NDArray[np.float64]]:
        r0, rho = _delta(self.q0, self.q1)
        v0 = -np.asarray(self.omega0, dtype=np.float64)
        v1 = -np.linalg.solve(left_jacobian(rho)[0], np.asarray(self.omega1, dtype=np.float64))
        T = self.duration
        # r(s) = c1 s + c2 s² + c3 s³ with r(0) = 0, r(T) = ρ, r'(0) = v0, r'(T) = v1
        c2 = (3 * rho - (2 * v0 + v1) * T) / T**2
        c3 = ((v0 + v1) * T - 2 * rho) / T**3
        return r0, np.stack([v0, c2, c3])

    def __call__(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``body_from_gcrf`` quaternions (N, 4) and body rates (N, 3) at ``t`` s from the start."""
        r0, (c1, c2, c3) = self._coefficients()
        s = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0, self.duration)[:, None]
        r = c1 * s + c2 * s**2 + c3 * s**3
        rdot = c1 + 2 * c2 * s + 3 * c3 * s**2
        q = (Rotation.from_rotvec(r) * r0).as_quat()
        omega = -np.einsum('nij,nj->ni', left_jacobian(r), rdot)
        return q, omega


__all__ = ['BangCoastBang', 'EigenaxisSlew', 'SmoothSlew', 'left_jacobian']
