"""Every setpoint-capable sensor: the attitude lies on the cone built from its own reading."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from scipy.spatial.transform import Rotation

from sensors.cardan import CardanAngle, CardanOrder, CardanSensor
from sensors.dihedral import DihedralSensor
from sensors.earth_sensor import EarthSensor
from sensors.frames import CardanBase
from sensors.gyros import RateGyro
from sensors.orbit import KeplerJ2Orbit
from sensors.radec import DeclinationSensor, RightAscensionSensor
from sensors.scene import Scene
from sensors.targets import (
    CANOPUS,
    EarthTarget,
    FrontTarget,
    MagneticFieldTarget,
    MomentumTarget,
    MoonTarget,
    NadirTarget,
    PositionTarget,
    StationTarget,
    SunTarget,
    VelocityTarget,
)
from sensors.timescales import utc_ns_from_iso
from sensors.vector import CartesianSensor, ElevationSensor, VectorSensor
from tests.conftest import data_path
from tests.strategies import random_rotations, random_units, seeds

N = 64
T0 = utc_ns_from_iso('2026-03-01T00:00:00')


def _scene(seed: int) -> Scene:
    from sensors.magnetic_field import MagneticModel

    rng = np.random.default_rng(seed)
    orbit = KeplerJ2Orbit.from_elements(
        T0,
        rng.uniform(6.8e6, 4.2e7),
        rng.uniform(0, 0.3),
        rng.uniform(0, np.pi),
        *rng.uniform(0, 2 * np.pi, 3),
    )
    t = T0 + np.sort(rng.integers(0, 86400 * 10**9, N))
    model = MagneticModel.from_cof(data_path('magnetic-field-wmm', 'WMM2025.COF'))
    return Scene.from_orbit(orbit, t, magnetic_model=model)


TARGETS = [
    SunTarget(),
    SunTarget(parallax=False),
    MoonTarget(),
    EarthTarget(),
    NadirTarget(),
    VelocityTarget(),
    MomentumTarget(),
    FrontTarget(),
    CANOPUS,
    PositionTarget(np.array([4e7, 1e7, -2e6])),
    StationTarget(0.76, 0.025, 150.0),
    MagneticFieldTarget(),
]


def _sensors(seed: int) -> list:
    rng = np.random.default_rng(seed)
    mount = Rotation.random(random_state=rng)
    u = random_units(seed + 1, 6)
    target = TARGETS[seed % len(TARGETS)]
    out = [
        RightAscensionSensor('ra', mount, observed=u[0]),
        DeclinationSensor('dec', mount, observed=u[0]),
        VectorSensor('vec', mount, reference=u[1], target=target),
        ElevationSensor('elev', mount, reference=u[1], target=target),
        CartesianSensor('cart', mount, reference=u[1], target=target),
        DihedralSensor('dih', mount, sensitive=u[2], zero_reference=u[3], target=target),
        EarthSensor('earth', mount, sensitive=u[2], zero_reference=u[4]),
    ]
    out += [
        CardanSensor('card', mount, order=o, angle=a, base=b)
        for o in CardanOrder
        for a in CardanAngle
        for b in CardanBase
    ]
    return out


@given(seeds)
def test_attitude_lies_on_its_own_cone(seed: int):
    scene = _scene(seed)
    attitude = random_rotations(seed + 7, N)
    for sensor in _sensors(seed):
        value = sensor.measure(scene, attitude)
        sp = sensor.setpoint(value, scene)
        err = np.abs(sp.error(attitude))[sp.valid]
        assert sp.valid.mean() > 0.9, sensor
        assert err.max() < 1e-12, (type(sensor).__name__, err.max())


@given(seeds)
def test_rate_gyro_meets_its_own_rate_constraint(seed: int):
    scene = _scene(seed)
    omega = np.random.default_rng(seed).normal(scale=0.05, size=(N, 3))
    gyro = RateGyro('g', random_rotations(seed, 1)[0], axis=random_units(seed, 1)[0])
    sp = gyro.setpoint(gyro.measure(scene, random_rotations(seed, N), omega), scene)
    assert np.abs(sp.error(omega)).max() < 1e-15


def test_declination_at_the_pole_is_an_invalid_setpoint():
    scene = _scene(1)
    sp = DeclinationSensor('dec').setpoint(np.full(N, np.pi / 2), scene)
    assert not sp.valid.any()


def test_cartesian_beyond_one_is_invalid():
    sp = CartesianSensor('c').setpoint(np.full(N, 1.2), _scene(2))
    assert not sp.valid.any()


def test_dihedral_zero_reference_along_the_axis_is_refused():
    from sensors.errors import FrameError

    with pytest.raises(
        FrameError, match='expected a zero reference not aligned with the sensitive axis'
    ):
        DihedralSensor('d', sensitive=np.array([0, 0, 1.0]), zero_reference=np.array([0, 0, 2.0]))
