"""Whether a sensor can be used at each epoch, and why not when it cannot.

An optical sensor is usable when its target can be seen at all (the Sun not eclipsed, a
station above its mask), lies in the sensor's field of view, and no inhibition applies (an
Earth sensor's Sun and Moon fields). For an Earth sensor the Earth's disc must meet the field:
its centre within the field grown by the apparent radius. Pseudo-sensors and gyros are always
usable. The answer is arrays over epochs: a boolean mask and a reason code.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.earth_sensor import EarthSensor
from sensors.scene import Scene
from sensors.sensor import Sensor


class Unusable(IntEnum):
    """Why a sensor cannot be used at an epoch (0: it can)."""

    USABLE = 0
    TARGET_HIDDEN = 1  # eclipsed Sun, station below its mask
    OUTSIDE_FIELD = 2
    SUN_INHIBITION = 3
    MOON_INHIBITION = 4


def usability(
    sensor: Sensor, scene: Scene, body_from_gcrf: Rotation
) -> tuple[NDArray[np.bool_], NDArray[np.uint8]]:
    """(usable mask, reason codes ``Unusable``) at each epoch, the first reason that applies."""
    n = len(scene)
    reason = np.zeros(n, dtype=np.uint8)
    target = getattr(sensor, 'target', None)
    if target is None:
        return np.ones(n, dtype=bool), reason
    hidden = ~target.visible(scene)
    sensor_from_gcrf = sensor.mounting.inv() * body_from_gcrf
    seen = sensor_from_gcrf.apply(target.direction_gcrf(scene))
    if isinstance(sensor, EarthSensor):
        rho = target.angular_radius(scene)
        inside = np.zeros(n, dtype=bool)
        # Grow the field by each epoch's apparent radius (few distinct values: round to 1e-4 rad).
        for r in np.unique(np.round(rho, 4)):
            rows = np.round(rho, 4) == r
            inside[rows] = sensor.field_of_view.with_margin(float(r)).contains(seen[rows])
        sun, moon = sensor.inhibited(scene, body_from_gcrf)
    else:
        inside = sensor.field_of_view.contains(seen)
        sun = moon = np.zeros(n, dtype=bool)
    for mask, code in (
        (moon, Unusable.MOON_INHIBITION),
        (sun, Unusable.SUN_INHIBITION),
        (~inside, Unusable.OUTSIDE_FIELD),
        (hidden, Unusable.TARGET_HIDDEN),
    ):
        reason[mask] = code
    return reason == 0, reason


__all__ = ['Unusable', 'usability']
