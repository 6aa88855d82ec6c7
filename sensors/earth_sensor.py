"""Earth sensors (MARMOTTES §8.10): dihedral angles of the Earth seen through its limb.

For a spherical Earth (MARMOTTES's model, with an infrared radius above the geoid) the limb is
symmetric about the Earth's centre, so a roll or pitch angle found from the limb crossings is
the dihedral angle of the centre: the measurement is that of a dihedral sensor aimed at the
Earth. What the limb changes is visibility: the Earth's disc (centre within the field grown by
the apparent radius) must meet the field, and the Sun and the Moon must stay out of their
inhibition fields. The Moon only inhibits when the Sun–spacecraft–Moon angle is below the
phase threshold (MARMOTTES: 0° means never, 180° always).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import Field, angle_between
from sensors.dihedral import DihedralSensor
from sensors.orbit import R_EARTH
from sensors.scene import Scene
from sensors.targets import EarthTarget, MoonTarget, SunTarget, Target

#: Height of the CO2 infrared horizon above the surface, metres (a usual Earth-sensor model).
INFRARED_HORIZON_HEIGHT_M = 40_000.0


@dataclass(frozen=True)
class EarthSensor(DihedralSensor):
    """A dihedral sensor whose target is the Earth, seen to its infrared limb.

    Attributes:
        sun_inhibition: Field (sensor frame) the Sun must stay out of; ``None`` for none.
        moon_inhibition: Field the Moon must stay out of; ``None`` for none.
        moon_phase_threshold_rad: Moon inhibits only when the Sun–spacecraft–Moon angle is
            below this (0: never; π: always).
    """

    target: Target = field(default_factory=lambda: EarthTarget(R_EARTH + INFRARED_HORIZON_HEIGHT_M))
    sun_inhibition: Field | None = None
    moon_inhibition: Field | None = None
    moon_phase_threshold_rad: float = np.pi

    def inhibited(
        self, scene: Scene, body_from_gcrf: Rotation
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """(Sun inhibits, Moon inhibits) at each epoch."""
        sensor_from_gcrf = self.mounting.inv() * body_from_gcrf
        n = len(scene)
        sun = np.zeros(n, dtype=bool)
        moon = np.zeros(n, dtype=bool)
        sun_dir = SunTarget(eclipsable=False).direction_gcrf(scene)
        if self.sun_inhibition is not None:
            sun = self.sun_inhibition.contains(
                sensor_from_gcrf.apply(sun_dir)
            ) & SunTarget().visible(scene)
        if self.moon_inhibition is not None:
            moon_dir = MoonTarget().direction_gcrf(scene)
            phase_ok = angle_between(sun_dir, moon_dir) < self.moon_phase_threshold_rad
            moon = self.moon_inhibition.contains(sensor_from_gcrf.apply(moon_dir)) & phase_ok
        return sun, moon


__all__ = ['INFRARED_HORIZON_HEIGHT_M', 'EarthSensor']
