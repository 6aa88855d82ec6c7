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

from sensors.dihedral import DihedralSensor
from sensors.orbit import R_EARTH
from sensors.targets import EarthTarget, Target

#: Height of the CO2 infrared horizon above the surface, metres (a usual Earth-sensor model).
INFRARED_HORIZON_HEIGHT_M = 40_000.0


@dataclass(frozen=True)
class EarthSensor(DihedralSensor):
    """A dihedral sensor whose target is the Earth, seen to its infrared limb.

    Its Sun and Moon inhibition fields and Moon phase threshold are the common sensor data
    (``Sensor``); ``sensors.controllability`` applies them.
    """

    target: Target = field(default_factory=lambda: EarthTarget(R_EARTH + INFRARED_HORIZON_HEIGHT_M))


__all__ = ['INFRARED_HORIZON_HEIGHT_M', 'EarthSensor']
