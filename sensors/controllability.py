"""Whether a sensor can be used at each epoch, and why not when it cannot.

An optical sensor is usable when its target can be seen at all (the Sun not eclipsed, a
station above its mask), lies in the sensor's field of view, and no inhibition applies: the
(uneclipsed) Sun, the Moon (when the Sun–spacecraft–Moon angle is below the phase threshold)
and the central body's disc must stay out of their inhibition fields. An extended body's disc
meets a field when its centre lies in the field grown by the apparent radius; for an Earth
sensor the Earth's disc must meet the field of view that way. Pseudo-sensors and gyros are
always usable. The answer is arrays over epochs: a boolean mask and a reason code.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.cones import Field, angle_between
from sensors.earth_sensor import EarthSensor
from sensors.scene import Scene
from sensors.sensor import Sensor
from sensors.targets import EarthTarget, MoonTarget, SunTarget, in_eclipse


class Unusable(IntEnum):
    """Why a sensor cannot be used at an epoch (0: it can)."""

    USABLE = 0
    TARGET_HIDDEN = 1  # eclipsed Sun, station below its mask
    OUTSIDE_FIELD = 2
    SUN_INHIBITION = 3
    MOON_INHIBITION = 4
    EARTH_INHIBITION = 5


def disc_meets(
    zone: Field, centre_sensor: NDArray[np.float64], radius_rad: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """True where a disc (centre unit vectors in the zone's frame, angular radius) meets the zone."""
    out = np.zeros(centre_sensor.shape[0], dtype=bool)
    key = np.round(radius_rad, 4)  # few distinct radii over a pass: grow the zone once per value
    for r in np.unique(key):
        rows = key == r
        out[rows] = zone.with_margin(float(r)).contains(centre_sensor[rows])
    return out


def inhibitions(
    sensor: Sensor, scene: Scene, body_from_gcrf: Rotation
) -> dict[Unusable, NDArray[np.bool_]]:
    """Where each of the sensor's inhibition fields applies, by reason."""
    n = len(scene)
    sensor_from_gcrf = sensor.mounting.inv() * body_from_gcrf
    out = {}
    sun_dir = SunTarget(eclipsable=False).direction_gcrf(scene)
    if sensor.sun_inhibition is not None:
        out[Unusable.SUN_INHIBITION] = sensor.sun_inhibition.contains(
            sensor_from_gcrf.apply(sun_dir)
        ) & ~in_eclipse(scene)
    if sensor.moon_inhibition is not None:
        moon_dir = MoonTarget().direction_gcrf(scene)
        phase = angle_between(sun_dir, moon_dir) < sensor.moon_phase_threshold_rad
        out[Unusable.MOON_INHIBITION] = (
            sensor.moon_inhibition.contains(sensor_from_gcrf.apply(moon_dir)) & phase
        )
    if sensor.earth_inhibition is not None:
        earth = EarthTarget()
        out[Unusable.EARTH_INHIBITION] = disc_meets(
            sensor.earth_inhibition,
            sensor_from_gcrf.apply(earth.direction_gcrf(scene)),
            earth.angular_radius(scene),
        )
    return {k: v if v.shape == (n,) else np.broadcast_to(v, (n,)) for k, v in out.items()}


def usability(
    sensor: Sensor, scene: Scene, body_from_gcrf: Rotation
) -> tuple[NDArray[np.bool_], NDArray[np.uint8]]:
    """(usable mask, reason codes ``Unusable``) at each epoch; the most basic reason wins."""
    n = len(scene)
    reason = np.zeros(n, dtype=np.uint8)
    for code, mask in sorted(inhibitions(sensor, scene, body_from_gcrf).items(), reverse=True):
        reason[mask] = code
    target = getattr(sensor, 'target', None)
    if target is not None:
        seen = (sensor.mounting.inv() * body_from_gcrf).apply(target.direction_gcrf(scene))
        if isinstance(sensor, EarthSensor):
            inside = disc_meets(sensor.field_of_view, seen, target.angular_radius(scene))
        else:
            inside = sensor.field_of_view.contains(seen)
        reason[~inside] = Unusable.OUTSIDE_FIELD
        reason[~target.visible(scene)] = Unusable.TARGET_HIDDEN
    return reason == 0, reason


__all__ = ['Unusable', 'disc_meets', 'inhibitions', 'usability']
