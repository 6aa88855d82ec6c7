"""Sensor definition files, fields of view, usability reasons and antenna gains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sensors.antenna import GaussianGainSensor, SampledGainSensor, Sinc2GainSensor
from sensors.cardan import CardanSensor
from sensors.catalogue import load_sensors
from sensors.cones import Cone, double_dihedral
from sensors.controllability import Unusable, usability
from sensors.dihedral import DihedralSensor
from sensors.earth_sensor import EarthSensor
from sensors.errors import SensorConfigError
from sensors.gyros import RateGyro
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import DirectionTarget, StationTarget, SunTarget, in_eclipse
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2025-06-01T00:00:00')
CATALOGUE = """
[sensors.sun_yaw]
type = "dihedral"
precision_deg = 0.01
mounting = { i = [0, 0, 1], j = [0, 1, 0] }
sensitive = [0, 0, 1]
zero_reference = [1, 0, 0]
target = "sun"
eclipse_margin_deg = 0.25
field_of_view = { double_dihedral = { half_widths_deg = [60, 60] } }

[sensors.earth_roll]
type = "earth"
sensitive = [1, 0, 0]
zero_reference = [0, 0, 1]
field_of_view = { cone = { axis = [0, 0, 1], half_angle_deg = 30 } }
sun_inhibition = { cone = { axis = [0, 0, 1], half_angle_deg = 15 } }
moon_phase_threshold_deg = 120

[sensors.pitch]
type = "cardan"
order = "YRP"
angle = "pitch"
base = "geocentric"

[sensors.gyro_x]
type = "rate_gyro"
axis = [1, 0, 0]
precision_deg = 0.001

[sensors.star]
type = "vector"
reference = [0, 0, 1]
target = { ra_deg = 10.0, dec_deg = -20.0 }
field_of_view = { margin_deg = 1, field = { difference = [{ cone = { axis = [0, 0, 1], half_angle_deg = 10 } }, { cone = { axis = [0, 0, 1], half_angle_deg = 1 } }] } }

[sensors.tm_antenna]
type = "sampled_gain"
axis = [0, 0, -1]
target = { station = { latitude_deg = 43.56, longitude_deg = 1.48, height_m = 150, min_elevation_deg = 5 } }
samples = { depointing_deg = [0, 30, 60, 90], gain_dB = [6, 4, 0, -10] }

[sensors.horn]
type = "gaussian_gain"
axis = [0, 0, 1]
target = "earth"
max_gain_dB = 20
theta0_deg = 5
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / 'sensors.toml'
    p.write_text(text)
    return p


def test_catalogue_builds_every_sensor(tmp_path: Path):
    sensors = load_sensors(_write(tmp_path, CATALOGUE))
    assert isinstance(sensors['sun_yaw'], DihedralSensor)
    assert sensors['sun_yaw'].threshold == pytest.approx(np.radians(0.01) / 10)
    np.testing.assert_allclose(sensors['sun_yaw'].to_body([1.0, 0, 0]), [0, 0, 1.0], atol=1e-15)
    assert isinstance(sensors['earth_roll'], EarthSensor)
    assert sensors['earth_roll'].moon_phase_threshold_rad == pytest.approx(np.radians(120))
    assert isinstance(sensors['pitch'], CardanSensor)
    assert isinstance(sensors['gyro_x'], RateGyro)
    assert isinstance(sensors['tm_antenna'], SampledGainSensor)
    assert isinstance(sensors['horn'], GaussianGainSensor)


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        (
            '[sensors.a]\ntype = "dihedra"\n',
            r"\[sensors.a\] type: expected one of .*did you mean 'dihedral'",
        ),
        (
            '[sensors.a]\ntype = "dihedral"\nsensitiv = [0, 0, 1]\n',
            r"\[sensors.a\] sensitiv: .*did you mean 'sensitive'",
        ),
        (
            '[sensors.a]\ntype = "vector"\nreference = [0, 0]\n',
            r'\[sensors.a\] reference: expected three numbers',
        ),
        (
            '[sensors.a]\ntype = "vector"\ntarget = "sunn"\n',
            r"\[sensors.a\] target: expected one of .*did you mean 'sun'",
        ),
        (
            '[sensors.a]\ntype = "rate_gyro"\nmounting = { i = [1, 0, 0], j = [1, 0, 0] }\n',
            r'\[sensors.a\] mounting: expected orthonormal axes',
        ),
        (
            '[sensors.a]\ntype = "cardan"\norder = "XYZ"\nangle = "roll"\n',
            r'\[sensors.a\] order: expected one of',
        ),
        (
            '[sensors.a]\ntype = "vector"\nfield_of_view = { cone = { axis = [0, 0, 1] } }\n',
            r'\[sensors.a\] field_of_view.cone.half_angle_deg: expected a number',
        ),
        ('[sensors\n', r'sensors.toml: \[sensors.\*\] TOML: expected valid TOML'),
    ],
)
def test_errors_name_the_sensor_and_key(tmp_path: Path, text: str, match: str):
    with pytest.raises(SensorConfigError, match=match):
        load_sensors(_write(tmp_path, text))


def test_double_dihedral_is_the_fig_10_field():
    fov = double_dihedral(np.radians(20), np.radians(25))
    az = np.radians([0, 19.9, 20.1, -19.9, -20.1])
    u = np.column_stack([np.cos(az), np.sin(az), np.zeros(5)])
    assert fov.contains(u).tolist() == [True, True, False, True, False]
    el = np.radians([24.9, 25.1, -24.9, -25.1])
    u = np.column_stack([np.cos(el), np.zeros(4), np.sin(el)])
    assert fov.contains(u).tolist() == [True, False, True, False]


def test_field_algebra_and_margins():
    ring = Cone([0, 0, 1], np.radians(10)) - Cone([0, 0, 1], np.radians(2))
    off = np.radians([1.0, 1.5, 5.0, 10.5, 11.5])
    u = np.column_stack([np.sin(off), np.zeros(5), np.cos(off)])
    assert ring.contains(u).tolist() == [False, False, True, False, False]
    assert ring.with_margin(np.radians(1)).contains(u).tolist() == [False, True, True, True, False]
    both = Cone([1, 0, 0], 0.5) | Cone([-1, 0, 0], 0.5)
    assert both.contains(np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0]])).tolist() == [
        True,
        True,
        False,
    ]


def _scene(hours: float = 3.0) -> Scene:
    orbit = KeplerJ2Orbit.from_elements(T0, 7_000e3, 0.001, np.radians(98.0), 0.3, 0.2, 0.1)
    return Scene.from_orbit(orbit, T0 + np.arange(0, int(hours * 3600), 20) * 10**9)


def _sun_pointing(scene: Scene, body_axis: np.ndarray) -> Rotation:
    sun = SunTarget().direction_gcrf(scene)
    # body_from_gcrf taking each epoch's Sun direction onto the body axis
    return Rotation.concatenate([Rotation.align_vectors([body_axis], [s])[0] for s in sun])


def test_usability_reasons_eclipse_and_field():
    scene = _scene()
    att = _sun_pointing(scene, np.array([1.0, 0, 0]))
    sensor = DihedralSensor(
        's',
        sensitive=np.array([0, 0, 1.0]),
        zero_reference=np.array([1.0, 0, 0]),
        field_of_view=double_dihedral(np.radians(30), np.radians(30)),
    )
    ok, why = usability(sensor, scene, att)
    eclipse = in_eclipse(scene)
    assert eclipse.any() and (~eclipse).any()
    assert (why[eclipse] == Unusable.TARGET_HIDDEN).all()
    assert ok[~eclipse].all()
    # Turn the sensor away from the Sun: outside its field when not eclipsed.
    turned = att * Rotation.from_rotvec([0, 0, np.pi / 2])
    ok2, why2 = usability(sensor, scene, turned)
    assert (why2[~eclipse] == Unusable.OUTSIDE_FIELD).all()
    assert not ok2.any()


def test_earth_sensor_sun_inhibition():
    scene = _scene(1.0)
    # Boresight +z on the Sun: the Earth is out of view and the Sun is in the inhibition cone.
    att = _sun_pointing(scene, np.array([0, 0, 1.0]))
    sensor = EarthSensor(
        'e',
        sensitive=np.array([1.0, 0, 0]),
        zero_reference=np.array([0, 0, 1.0]),
        field_of_view=Cone([0, 0, 1], np.radians(179)),
        sun_inhibition=Cone([0, 0, 1], np.radians(5)),
    )
    _, why = usability(sensor, scene, att)
    lit = ~in_eclipse(scene)
    assert (why[lit] == Unusable.SUN_INHIBITION).all()


def test_station_elevation_mask():
    scene = _scene(12.0)
    station = StationTarget(np.radians(43.56), np.radians(1.48), 150.0, np.radians(5.0))
    elev = station.elevation(scene)
    assert (station.visible(scene) == (elev >= np.radians(5.0))).all()
    assert station.visible(scene).any() and not station.visible(scene).all()
    # Independent check: elevation from the ENU frame built by hand.
    lat, lon = np.radians(43.56), np.radians(1.48)
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    los = scene.r_itrf - station.position_itrf()
    ref = np.pi / 2 - np.arccos(los @ up / np.linalg.norm(los, axis=1))
    np.testing.assert_allclose(elev, ref, atol=1e-12)


def test_antenna_gains():
    theta = np.radians([0, 15, 45, 120])
    sampled = SampledGainSensor(
        's', theta_samples=np.radians([10, 30, 60, 90]), gain_samples=np.array([6, 4, 0, -10.0])
    )
    np.testing.assert_allclose(
        sampled.gain(theta), [6, 5.5, 2, -10]
    )  # constant outside, linear inside
    sinc = Sinc2GainSensor('c', max_gain_dB=20.0, theta0_rad=np.radians(5))
    x = 15 / 5
    np.testing.assert_allclose(
        sinc.gain(theta[:2]), [20.0, 20 + 10 * np.log10((np.sin(x) / x) ** 2)]
    )
    gauss = GaussianGainSensor('g', max_gain_dB=20.0, theta0_rad=np.radians(5))
    np.testing.assert_allclose(gauss.gain(theta[:2]), [20.0, 10 * np.log10(100 * np.exp(-9 / 2))])
    star = DirectionTarget(np.array([0, 0, 1.0]))
    scene = _scene(0.1)
    g = Sinc2GainSensor('c', axis=np.array([0, 0, 1.0]), target=star, max_gain_dB=3.0).measure(
        scene, Rotation.identity(len(scene))
    )
    np.testing.assert_allclose(g, 3.0)
    with pytest.raises(TypeError, match='for measurement only'):
        sampled.setpoint(1.0, scene)


def test_star_tracker_earth_exclusion_uses_the_disc():
    scene = _scene(1.0)
    # Boresight +z on nadir: the Earth's disc fills the exclusion cone.
    from sensors.targets import EarthTarget

    att = Rotation.concatenate(
        [Rotation.align_vectors([[0, 0, 1.0]], [e])[0] for e in EarthTarget().direction_gcrf(scene)]
    )
    star = DihedralSensor(
        'st',
        sensitive=np.array([1.0, 0, 0]),
        zero_reference=np.array([0, 0, 1.0]),
        target=DirectionTarget(np.array([0, 0, 1.0])),
        earth_inhibition=Cone([0, 0, 1], np.radians(1)),
    )
    _, why = usability(star, scene, att)
    assert (why == Unusable.EARTH_INHIBITION).all()
    # Body turned 170° about x: the boresight is 170° from the Earth's centre, the disc's edge
    # (radius about 66° at 620 km) 104° away; turned 60°, the boresight is still on the disc.
    away = Rotation.from_rotvec([np.radians(170), 0, 0]) * att
    near = Rotation.from_rotvec([np.radians(60), 0, 0]) * att
    _, why_near = usability(star, scene, near)
    assert (why_near == Unusable.EARTH_INHIBITION).all()
    _, why_away = usability(star, scene, away)
    assert not (why_away == Unusable.EARTH_INHIBITION).any()
