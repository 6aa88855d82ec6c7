"""Function sensors and antenna-gain sensors (MARMOTTES §8.11–§8.14): measurement only.

They read a function of the depointing angle θ between an antenna axis (sensor frame) and the
target direction: a sampled gain table (linear interpolation, constant outside the samples),
a sinc² pattern ``10 log10(K (sin x / x)²)`` or a Gaussian ``10 log10(K exp(−x²/2))`` with
x = θ/θ0, in dB, K the linear maximum gain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import angle_between
from sensors.scene import Scene
from sensors.sensor import Sensor, SensorKind
from sensors.targets import PositionTarget, Target


@dataclass(frozen=True)
class FunctionSensor(Sensor):
    """Any function of the depointing angle (radians → user units)."""

    axis: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    target: Target = field(default_factory=lambda: PositionTarget(np.zeros(3)))
    function: Callable[[NDArray[np.float64]], NDArray[np.float64]] = np.cos

    kind = SensorKind.MEASUREMENT_ONLY

    def depointing(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:
        """θ: angle between the antenna axis and the target, radians, (N,)."""
        return angle_between(
            body_from_gcrf.apply(self.target.direction_gcrf(scene)), self.to_body(self.axis)
        )

    def gain(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """The function of θ."""
        return np.asarray(self.function(theta), dtype=np.float64)

    def measure(self, scene: Scene, body_from_gcrf: Rotation) -> NDArray[np.float64]:  # noqa: D102
        return self.gain(self.depointing(scene, body_from_gcrf))


@dataclass(frozen=True)
class SampledGainSensor(FunctionSensor):
    """Gain from samples (θ_k rad, g_k dB), linear in θ between them, constant outside."""

    theta_samples: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, np.pi]))
    gain_samples: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0]))

    def __post_init__(self) -> None:
        if np.any(np.diff(self.theta_samples) <= 0):
            msg = f'{self.name}: expected strictly increasing depointing samples, found {list(self.theta_samples)}'
            raise ValueError(msg)

    def gain(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:  # noqa: D102
        return np.interp(theta, self.theta_samples, self.gain_samples)


@dataclass(frozen=True)
class Sinc2GainSensor(FunctionSensor):
    """``10 log10(K (sin x / x)²)`` dB with x = θ/θ0; K = 10^(max_gain_dB/10)."""

    max_gain_dB: float = 0.0
    theta0_rad: float = 0.1

    def gain(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:  # noqa: D102
        x = np.asarray(theta) / self.theta0_rad
        with np.errstate(divide='ignore'):
            return self.max_gain_dB + 20.0 * np.log10(np.abs(np.sinc(x / np.pi)))


@dataclass(frozen=True)
class GaussianGainSensor(FunctionSensor):
    """``10 log10(K exp(−x²/2))`` dB with x = θ/θ0 (invertible, but never a setpoint)."""

    max_gain_dB: float = 0.0
    theta0_rad: float = 0.1

    def gain(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:  # noqa: D102
        x = np.asarray(theta) / self.theta0_rad
        return self.max_gain_dB - 10.0 * np.log10(np.e) * x * x / 2.0


__all__ = ['FunctionSensor', 'GaussianGainSensor', 'SampledGainSensor', 'Sinc2GainSensor']
