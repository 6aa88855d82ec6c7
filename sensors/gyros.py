"""Rate gyros and integrating gyros (MARMOTTES §8.16–§8.17): kinematic sensors.

A rate gyro reads ω·a, the body rate (relative to GCRF, in satellite axes, rad/s) projected on
its sensitive axis. An integrating gyro reads the time integral of that rate since its zero
(its first use, or the last reset by telecommand); it is a sum of non-coplanar rotations, not
a geometric angle, and it is not wrapped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from sensors.scene import Scene
from sensors.sensor import Sensor, SensorKind, tile
from sensors.setpoints import KinematicSetpoint


@dataclass(frozen=True)
class RateGyro(Sensor):
    """Rate about ``axis`` (sensor frame), rad/s."""

    axis: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    kind = SensorKind.KINEMATIC

    def axis_body(self) -> NDArray[np.float64]:
        """The unit sensitive axis in the satellite frame."""
        a = self.to_body(self.axis)
        return a / np.linalg.norm(a)

    def measure_rate(self, omega_body: ArrayLike) -> NDArray[np.float64]:
        """ω · axis for body rates (N, 3) rad/s."""
        return np.atleast_2d(np.asarray(omega_body, dtype=np.float64)) @ self.axis_body()

    def measure(
        self, scene: Scene, body_from_gcrf: Rotation, omega_body: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate; a gyro needs the body rates, not only the attitude.

        Raises:
            ValueError: Without ``omega_body``.
        """
        if omega_body is None:
            msg = f'{self.name}: expected body rates (omega_body) to measure a rate, found none'
            raise ValueError(msg)
        return self.measure_rate(omega_body)

    def setpoint(self, value: ArrayLike, scene: Scene) -> KinematicSetpoint:
        """Ω · axis = ω over the step."""
        n = len(scene)
        rate = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)).copy()
        return KinematicSetpoint(tile(self.axis_body(), n), rate, np.isfinite(rate))


@dataclass(frozen=True)
class IntegratingGyro(RateGyro):
    """Integral of the rate about ``axis`` since the zero, radians.

    Attributes:
        resets: (epoch ns, value rad) pairs: at each epoch the integral is set to the value.
    """

    resets: tuple[tuple[int, float], ...] = ()

    def integrate(self, t_ns: ArrayLike, omega_body: ArrayLike) -> NDArray[np.float64]:
        """Integrated angle at each epoch (trapezoidal rule on the sampled rates).

        The integral starts at zero at the first epoch (the sensor's first use) and restarts
        from the reset value at each reset epoch.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        rate = self.measure_rate(omega_body)
        dt = np.diff(t) * 1e-9
        steps = 0.5 * (rate[1:] + rate[:-1]) * dt
        out = np.concatenate([[0.0], np.cumsum(steps)])
        for t_reset, value in sorted(self.resets):
            after = t >= t_reset
            if not after.any():
                continue
            k = int(np.argmax(after))
            # The value at the reset epoch is the reset value; later ones add from there.
            base = out[k]
            if t[k] > t_reset and k > 0:
                frac = (t_reset - t[k - 1]) / (t[k] - t[k - 1])
                base = out[k - 1] + (out[k] - out[k - 1]) * frac
            out[after] = out[after] - base + value
        return out

    def setpoint_from_readings(
        self, t_ns: ArrayLike, readings: ArrayLike, scene: Scene
    ) -> KinematicSetpoint:
        """Rate setpoints over each step: ω = (A(t+h) − A(t)) / h (MARMOTTES §3.2).

        Row k constrains the step from epoch k to k+1; the last row repeats the previous one.
        Steps across a reset are invalid.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        a = np.asarray(readings, dtype=np.float64)
        h = np.diff(t) * 1e-9
        rate = np.diff(a) / h
        valid = h > 0
        for t_reset, _ in self.resets:
            valid &= ~((t[:-1] < t_reset) & (t[1:] >= t_reset))
        rate = np.concatenate([rate, rate[-1:]])
        valid = np.concatenate([valid, valid[-1:]])
        return KinematicSetpoint(tile(self.axis_body(), t.size), rate, valid)


__all__ = ['IntegratingGyro', 'RateGyro']
