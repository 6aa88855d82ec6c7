"""Targets: the inertial directions optical sensors look at, seen from the spacecraft.

Every target answers ``direction_gcrf(scene) -> (N, 3)`` unit vectors from the spacecraft, in
GCRF, and ``visible(scene) -> (N,)`` (eclipses, elevation masks); extended bodies also give
their apparent angular radius. Names follow MARMOTTES §8.5: Sun (with the spacecraft's
parallax), pseudo-Sun (never eclipsed), Earth–Sun (no parallax), Moon, Earth centre, nadir (on
the WGS84 ellipsoid), velocity, orbital momentum, "front" (in the orbit plane, ahead, normal to
the radial), an inertial direction, a position (with parallax), a ground station (with an
elevation mask), Polaris and Canopus, and the geomagnetic field.
"""

from __future__ import annotations

from dataclasses import dataclass

import erfa
import numpy as np
from numpy.typing import NDArray

from sensors.cones import angle_between
from sensors.ephemerides import MOON_RADIUS_M, SUN_RADIUS_M
from sensors.errors import SensorError
from sensors.orbit import R_EARTH
from sensors.scene import Scene


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class Target:
    """A direction to look at, seen from the spacecraft."""

    name = 'target'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:
        """Unit vectors from the spacecraft toward the target, GCRF, (N, 3)."""
        raise NotImplementedError

    def visible(self, scene: Scene) -> NDArray[np.bool_]:
        """True where the target can be seen at all (before any field of view)."""
        return np.ones(len(scene), dtype=bool)

    def angular_radius(self, scene: Scene) -> NDArray[np.float64]:
        """Apparent angular radius, radians (0 for a point)."""
        return np.zeros(len(scene))


@dataclass(frozen=True)
class SunTarget(Target):
    """The Sun's centre, with the spacecraft's parallax; eclipsed by the Earth.

    Attributes:
        eclipsable: False for MARMOTTES's pseudo-Sun (visible through the Earth).
        eclipse_margin_rad: Angle added to the Earth's apparent radius in the eclipse test.
        parallax: False for the Earth–Sun direction (MARMOTTES "Terre-Soleil").
    """

    eclipsable: bool = True
    eclipse_margin_rad: float = 0.0
    parallax: bool = True
    name = 'sun'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(scene.sun_gcrf - scene.r_gcrf) if self.parallax else _unit(scene.sun_gcrf)

    def angular_radius(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return np.arcsin(SUN_RADIUS_M / np.linalg.norm(scene.sun_gcrf - scene.r_gcrf, axis=1))

    def visible(self, scene: Scene) -> NDArray[np.bool_]:  # noqa: D102
        if not self.eclipsable:
            return np.ones(len(scene), dtype=bool)
        return ~in_eclipse(scene, margin_rad=self.eclipse_margin_rad)


@dataclass(frozen=True)
class MoonTarget(Target):
    """The Moon's centre, with parallax."""

    name = 'moon'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(scene.moon_gcrf - scene.r_gcrf)

    def angular_radius(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return np.arcsin(MOON_RADIUS_M / np.linalg.norm(scene.moon_gcrf - scene.r_gcrf, axis=1))


@dataclass(frozen=True)
class EarthTarget(Target):
    """The Earth's centre (the central body); its apparent radius uses ``radius_m``.

    Attributes:
        radius_m: Radius of the sphere seen (an Earth sensor's infrared horizon lies about
            40 km above the surface).
    """

    radius_m: float = R_EARTH
    name = 'earth'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(-scene.r_gcrf)

    def angular_radius(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return np.arcsin(np.clip(self.radius_m / np.linalg.norm(scene.r_gcrf, axis=1), 0.0, 1.0))


@dataclass(frozen=True)
class NadirTarget(Target):
    """Toward the point of the WGS84 ellipsoid whose normal passes through the spacecraft."""

    name = 'nadir'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        r = scene.r_itrf
        lon, lat, _ = erfa.gc2gd(1, r)
        normal_itrf = np.column_stack(
            [np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)]
        )
        return scene.itrf_from_gcrf.inv().apply(-normal_itrf)


@dataclass(frozen=True)
class VelocityTarget(Target):
    """Along the spacecraft's GCRF velocity."""

    name = 'velocity'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(scene.v_gcrf)


@dataclass(frozen=True)
class MomentumTarget(Target):
    """Along the orbital angular momentum ``r ∧ v``."""

    name = 'momentum'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(np.cross(scene.r_gcrf, scene.v_gcrf))


@dataclass(frozen=True)
class FrontTarget(Target):
    """In the orbit plane, normal to the radial, ahead (MARMOTTES "devant": s = w ∧ q)."""

    name = 'front'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        w = _unit(np.cross(scene.r_gcrf, scene.v_gcrf))
        return np.cross(w, _unit(scene.r_gcrf))


@dataclass(frozen=True)
class DirectionTarget(Target):
    """A fixed inertial direction (GCRF), used as is (no parallax): a star."""

    direction: NDArray[np.float64]
    label: str = 'direction'

    @classmethod
    def from_radec(cls, ra_rad: float, dec_rad: float, label: str = 'direction') -> DirectionTarget:
        """From right ascension and declination in GCRF (ICRS), radians."""
        return cls(
            np.array(
                [
                    np.cos(dec_rad) * np.cos(ra_rad),
                    np.cos(dec_rad) * np.sin(ra_rad),
                    np.sin(dec_rad),
                ]
            ),
            label,
        )

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return np.tile(_unit(np.asarray(self.direction, dtype=np.float64)), (len(scene), 1))


#: Reference stars at J2000 (ICRS), Hipparcos positions (proper motion and aberration ignored).
POLARIS = DirectionTarget.from_radec(np.radians(37.95456067), np.radians(89.26410897), 'polaris')
CANOPUS = DirectionTarget.from_radec(np.radians(95.98795783), np.radians(-52.69566138), 'canopus')


@dataclass(frozen=True)
class PositionTarget(Target):
    """A point given by its GCRF position (metres), seen with parallax (an emitter, a GPS satellite)."""

    position_gcrf: NDArray[np.float64]
    label: str = 'position'

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        p = np.broadcast_to(np.asarray(self.position_gcrf, dtype=np.float64), scene.r_gcrf.shape)
        return _unit(p - scene.r_gcrf)


@dataclass(frozen=True)
class StationTarget(Target):
    """A ground station on the WGS84 ellipsoid, visible above its elevation mask.

    Attributes:
        latitude_rad: Geodetic latitude.
        longitude_rad: Longitude, east positive.
        height_m: Height above the ellipsoid.
        min_elevation_rad: Elevation mask: the spacecraft must be at least this high.
    """

    latitude_rad: float
    longitude_rad: float
    height_m: float = 0.0
    min_elevation_rad: float = 0.0
    label: str = 'station'

    def position_itrf(self) -> NDArray[np.float64]:
        """The station's ITRF position, metres."""
        return np.asarray(
            erfa.gd2gc(1, self.longitude_rad, self.latitude_rad, self.height_m), dtype=np.float64
        )

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        station_gcrf = scene.itrf_from_gcrf.inv().apply(self.position_itrf())
        return _unit(station_gcrf - scene.r_gcrf)

    def elevation(self, scene: Scene) -> NDArray[np.float64]:
        """Elevation of the spacecraft above the station's horizon, radians."""
        s = self.position_itrf()
        up = np.array(
            [
                np.cos(self.latitude_rad) * np.cos(self.longitude_rad),
                np.cos(self.latitude_rad) * np.sin(self.longitude_rad),
                np.sin(self.latitude_rad),
            ]
        )
        los = _unit(scene.r_itrf - s)
        return np.arcsin(np.clip(los @ up, -1.0, 1.0))

    def visible(self, scene: Scene) -> NDArray[np.bool_]:  # noqa: D102
        return self.elevation(scene) >= self.min_elevation_rad


@dataclass(frozen=True)
class MagneticFieldTarget(Target):
    """Along the geomagnetic field at the spacecraft (GCRF), from the scene's field model."""

    name = 'magnetic_field'

    def field_gcrf(self, scene: Scene) -> NDArray[np.float64]:
        """Field vector in GCRF, tesla, (N, 3)."""
        if scene.magnetic_model is None:
            msg = 'magnetic field target: expected a scene with a magnetic model, found none'
            raise SensorError(msg)
        b_itrf = scene.magnetic_model.field_itrf(scene.r_itrf, scene.decimal_year, strict=False)
        return scene.itrf_from_gcrf.inv().apply(b_itrf)

    def direction_gcrf(self, scene: Scene) -> NDArray[np.float64]:  # noqa: D102
        return _unit(self.field_gcrf(scene))


def in_eclipse(
    scene: Scene, *, margin_rad: float = 0.0, earth_radius_m: float = R_EARTH
) -> NDArray[np.bool_]:
    """True where the Sun's centre is hidden by the Earth (or within ``margin_rad`` of its limb).

    The test is on apparent angles seen from the spacecraft: the Sun's centre is behind the
    Earth's disc when its angular distance from the Earth's centre is below the Earth's
    apparent radius (plus the margin), and the Sun is farther than the Earth. With margin 0 this
    is the middle of the penumbra.
    """
    to_sun = scene.sun_gcrf - scene.r_gcrf
    to_earth = -scene.r_gcrf
    rho = np.arcsin(np.clip(earth_radius_m / np.linalg.norm(to_earth, axis=1), 0.0, 1.0))
    sep = angle_between(to_sun, to_earth)
    return (sep < rho + margin_rad) & (np.einsum('ij,ij->i', to_sun, to_earth) > 0.0)


__all__ = [
    'CANOPUS',
    'POLARIS',
    'DirectionTarget',
    'EarthTarget',
    'FrontTarget',
    'MagneticFieldTarget',
    'MomentumTarget',
    'MoonTarget',
    'NadirTarget',
    'PositionTarget',
    'StationTarget',
    'SunTarget',
    'Target',
    'VelocityTarget',
    'in_eclipse',
]
