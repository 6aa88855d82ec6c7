"""Sensor definition files (TOML) in MARMOTTES's vocabulary, in English.

Angles are in degrees in the file (keys end in ``_deg``) and radians inside. Vectors are given
in the sensor frame; ``mounting`` gives the satellite-frame coordinates of the sensor's i and j
axes (k = i ∧ j). Example::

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

    [sensors.pitch_angle]
    type = "cardan"
    order = "YRP"           # initials in order of application: Y yaw, R roll, P pitch
    angle = "pitch"
    base = "geocentric"     # geocentric | orbital_tnw | orbital_qsw | inertial

    [sensors.gyro_x]
    type = "rate_gyro"
    axis = [1, 0, 0]
    precision_deg = 0.001   # rad/s inside: the unit of a rate gyro's precision is deg/s here

Types: ``right_ascension``, ``declination``, ``vector``, ``elevation``, ``cartesian``,
``dihedral``, ``earth``, ``sampled_gain``, ``sinc2_gain``, ``gaussian_gain``, ``cardan``,
``rate_gyro``, ``integrating_gyro``. Targets: ``sun``, ``pseudo_sun``, ``earth_sun``,
``moon``, ``earth``, ``nadir``, ``velocity``, ``momentum``, ``front``, ``polaris``,
``canopus``, ``magnetic_field``, or a table: ``{ direction = [x, y, z] }``,
``{ ra_deg = …, dec_deg = … }``, ``{ position = [x, y, z] }`` (GCRF, metres),
``{ station = { latitude_deg, longitude_deg, height_m, min_elevation_deg } }``.
Fields of view: ``{ cone = { axis, half_angle_deg } }``, ``{ double_dihedral = {
half_widths_deg = [w1, w2], boresight, axis } }``, ``{ union = [f, g] }``,
``{ intersection = [f, g] }``, ``{ difference = [f, g] }``, ``{ margin_deg = m, field = f }``.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sensors.antenna import GaussianGainSensor, SampledGainSensor, Sinc2GainSensor
from sensors.cardan import CardanAngle, CardanOrder, CardanSensor
from sensors.cones import Cone, Difference, Field, Intersection, Union, double_dihedral
from sensors.dihedral import DihedralSensor
from sensors.earth_sensor import EarthSensor
from sensors.errors import FrameError, SensorConfigError
from sensors.frames import CardanBase
from sensors.gyros import IntegratingGyro, RateGyro
from sensors.radec import DeclinationSensor, RightAscensionSensor
from sensors.sensor import Sensor, mounting_from_axes
from sensors.targets import (
    CANOPUS,
    POLARIS,
    DirectionTarget,
    EarthTarget,
    FrontTarget,
    MagneticFieldTarget,
    MomentumTarget,
    MoonTarget,
    NadirTarget,
    PositionTarget,
    StationTarget,
    SunTarget,
    Target,
    VelocityTarget,
)
from sensors.vector import CartesianSensor, ElevationSensor, VectorSensor

_COMMON = {
    'type',
    'precision_deg',
    'precision',
    'mounting',
    'calibration',
    'field_of_view',
    'sun_inhibition',
    'moon_inhibition',
    'earth_inhibition',
    'moon_phase_threshold_deg',
}
_TYPES: dict[str, tuple[type[Sensor], set[str]]] = {
    'right_ascension': (RightAscensionSensor, {'observed'}),
    'declination': (DeclinationSensor, {'observed'}),
    'vector': (VectorSensor, {'reference', 'target', 'eclipse_margin_deg'}),
    'elevation': (ElevationSensor, {'reference', 'target', 'eclipse_margin_deg'}),
    'cartesian': (CartesianSensor, {'reference', 'target', 'eclipse_margin_deg'}),
    'dihedral': (DihedralSensor, {'sensitive', 'zero_reference', 'target', 'eclipse_margin_deg'}),
    'earth': (
        EarthSensor,
        {
            'sensitive',
            'zero_reference',
            'sun_inhibition',
            'moon_inhibition',
            'moon_phase_threshold_deg',
        },
    ),
    'sampled_gain': (SampledGainSensor, {'axis', 'target', 'samples'}),
    'sinc2_gain': (Sinc2GainSensor, {'axis', 'target', 'max_gain_dB', 'theta0_deg'}),
    'gaussian_gain': (GaussianGainSensor, {'axis', 'target', 'max_gain_dB', 'theta0_deg'}),
    'cardan': (CardanSensor, {'order', 'angle', 'base'}),
    'rate_gyro': (RateGyro, {'axis'}),
    'integrating_gyro': (IntegratingGyro, {'axis'}),
}
_NAMED_TARGETS: dict[str, Callable[[float], Target]] = {
    'sun': lambda m: SunTarget(eclipse_margin_rad=m),
    'pseudo_sun': lambda m: SunTarget(eclipsable=False),
    'earth_sun': lambda m: SunTarget(parallax=False, eclipse_margin_rad=m),
    'moon': lambda m: MoonTarget(),
    'earth': lambda m: EarthTarget(),
    'nadir': lambda m: NadirTarget(),
    'velocity': lambda m: VelocityTarget(),
    'momentum': lambda m: MomentumTarget(),
    'front': lambda m: FrontTarget(),
    'polaris': lambda m: POLARIS,
    'canopus': lambda m: CANOPUS,
    'magnetic_field': lambda m: MagneticFieldTarget(),
}


class _Reader:
    def __init__(self, path: Path | None, name: str, table: dict[str, Any]) -> None:
        self.path = path
        self.name = name
        self.table = table

    def fail(self, key: str, expected: str, found: object) -> SensorConfigError:
        return SensorConfigError(self.path, self.name, key, expected, repr(found))

    def vector(self, key: str, value: object = None) -> np.ndarray:
        value = self.table.get(key) if value is None else value
        if not (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(x, int | float) for x in value)
        ):
            raise self.fail(key, 'three numbers', value)
        v = np.asarray(value, dtype=np.float64)
        if np.linalg.norm(v) == 0:
            raise self.fail(key, 'a non-zero vector', value)
        return v / np.linalg.norm(v)

    def number(self, key: str, value: object = None) -> float:
        value = self.table.get(key) if value is None else value
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.fail(key, 'a number', value)
        return float(value)

    def angle(self, key: str) -> float:
        return np.radians(self.number(key))

    def field(self, key: str, spec: object) -> Field:
        if not isinstance(spec, dict) or len(spec) not in (1, 2):
            raise self.fail(
                key,
                'a field table (cone, double_dihedral, union, intersection, difference, margin_deg)',
                spec,
            )
        if 'margin_deg' in spec:
            if 'field' not in spec:
                raise self.fail(f'{key}.field', 'the field the margin applies to', None)
            return self.field(f'{key}.field', spec['field']).with_margin(
                np.radians(self.number(f'{key}.margin_deg', spec['margin_deg']))
            )
        ((kind, body),) = spec.items()
        where = f'{key}.{kind}'
        if kind == 'cone':
            if not isinstance(body, dict):
                raise self.fail(where, 'a table with axis and half_angle_deg', body)
            return Cone(
                self.vector(f'{where}.axis', body.get('axis')),
                float(
                    np.radians(self.number(f'{where}.half_angle_deg', body.get('half_angle_deg')))
                ),
            )
        if kind == 'double_dihedral':
            widths = body.get('half_widths_deg') if isinstance(body, dict) else None
            if not (isinstance(widths, list) and len(widths) == 2):
                raise self.fail(f'{where}.half_widths_deg', 'two angles', widths)
            bore = (
                self.vector(f'{where}.boresight', body['boresight'])
                if 'boresight' in body
                else np.array([1.0, 0.0, 0.0])
            )
            axis = (
                self.vector(f'{where}.axis', body['axis'])
                if 'axis' in body
                else np.array([0.0, 0.0, 1.0])
            )
            return double_dihedral(np.radians(widths[0]), np.radians(widths[1]), bore, axis)
        if kind in ('union', 'intersection', 'difference'):
            if not (isinstance(body, list) and len(body) == 2):
                raise self.fail(where, 'a list of two fields', body)
            a, b = (self.field(f'{where}[{i}]', f) for i, f in enumerate(body))
            return {'union': Union, 'intersection': Intersection, 'difference': Difference}[kind](
                a, b
            )
        raise self.fail(
            key, 'one of cone, double_dihedral, union, intersection, difference, margin_deg', kind
        )

    def target(self) -> Target:
        spec = self.table.get('target', 'sun')
        margin = (
            np.radians(self.number('eclipse_margin_deg'))
            if 'eclipse_margin_deg' in self.table
            else 0.0
        )
        if isinstance(spec, str):
            if spec not in _NAMED_TARGETS:
                close = difflib.get_close_matches(spec, list(_NAMED_TARGETS), n=1)
                raise self.fail(
                    'target',
                    f'one of {sorted(_NAMED_TARGETS)}'
                    + (f' (did you mean {close[0]!r}?)' if close else ''),
                    spec,
                )
            return _NAMED_TARGETS[spec](margin)
        if isinstance(spec, dict):
            if 'direction' in spec:
                return DirectionTarget(self.vector('target.direction', spec['direction']))
            if 'ra_deg' in spec and 'dec_deg' in spec:
                return DirectionTarget.from_radec(
                    np.radians(self.number('target.ra_deg', spec['ra_deg'])),
                    np.radians(self.number('target.dec_deg', spec['dec_deg'])),
                )
            if 'position' in spec:
                pos = spec['position']
                if not (isinstance(pos, list) and len(pos) == 3):
                    raise self.fail('target.position', 'three numbers (GCRF, metres)', pos)
                return PositionTarget(np.asarray(pos, dtype=np.float64))
            if 'station' in spec and isinstance(spec['station'], dict):
                st = spec['station']
                return StationTarget(
                    np.radians(self.number('target.station.latitude_deg', st.get('latitude_deg'))),
                    np.radians(
                        self.number('target.station.longitude_deg', st.get('longitude_deg'))
                    ),
                    float(st.get('height_m', 0.0)),
                    np.radians(float(st.get('min_elevation_deg', 0.0))),
                )
        raise self.fail(
            'target',
            'a target name or a table (direction, ra_deg/dec_deg, position, station)',
            spec,
        )


def sensor_from_table(name: str, table: dict[str, Any], path: Path | None = None) -> Sensor:
    """Build one sensor from its TOML table.

    Raises:
        SensorConfigError: Naming the sensor and the key, on any missing, unknown or ill-typed key.
    """
    r = _Reader(path, name, table)
    kind = table.get('type')
    if kind not in _TYPES:
        close = difflib.get_close_matches(str(kind), list(_TYPES), n=1)
        raise r.fail(
            'type',
            f'one of {sorted(_TYPES)}' + (f' (did you mean {close[0]!r}?)' if close else ''),
            kind,
        )
    cls, own = _TYPES[kind]
    for key in table:
        if key not in _COMMON | own:
            close = difflib.get_close_matches(key, sorted(_COMMON | own), n=1)
            raise r.fail(
                key,
                f'a key of a {kind} sensor ({", ".join(sorted(_COMMON | own))})'
                + (f' (did you mean {close[0]!r}?)' if close else ''),
                key,
            )
    kwargs: dict[str, Any] = {'name': name}
    if 'precision_deg' in table:
        kwargs['precision'] = r.angle('precision_deg')
    elif 'precision' in table:
        kwargs['precision'] = r.number('precision')
    if 'mounting' in table:
        m = table['mounting']
        if not isinstance(m, dict) or not {'i', 'j'} <= set(m):
            raise r.fail('mounting', 'a table with i and j (satellite-frame axes)', m)
        try:
            kwargs['body_from_sensor'] = mounting_from_axes(
                r.vector('mounting.i', m['i']), r.vector('mounting.j', m['j'])
            )
        except FrameError as err:
            raise r.fail('mounting', 'orthonormal axes i and j', m) from err
    if 'calibration' in table:
        c = table['calibration']
        if not isinstance(c, dict):
            raise r.fail('calibration', 'a table with axis and angle_deg', c)
        kwargs['calibration_axis'] = r.vector('calibration.axis', c.get('axis'))
        kwargs['calibration_angle'] = float(
            np.radians(r.number('calibration.angle_deg', c.get('angle_deg')))
        )
    if 'field_of_view' in table:
        kwargs['field_of_view'] = r.field('field_of_view', table['field_of_view'])
    for key in ('observed', 'reference', 'sensitive', 'zero_reference', 'axis'):
        if key in own and key in table:
            kwargs[key] = r.vector(key)
    if 'target' in own:
        kwargs['target'] = r.target()
    for key in ('sun_inhibition', 'moon_inhibition', 'earth_inhibition'):
        if key in table:
            kwargs[key] = r.field(key, table[key])
    if 'moon_phase_threshold_deg' in table:
        kwargs['moon_phase_threshold_rad'] = r.angle('moon_phase_threshold_deg')
    if kind == 'sampled_gain':
        s = table.get('samples')
        if not (
            isinstance(s, dict)
            and isinstance(s.get('depointing_deg'), list)
            and isinstance(s.get('gain_dB'), list)
            and len(s['depointing_deg']) == len(s['gain_dB']) >= 2
        ):
            raise r.fail(
                'samples', 'a table of depointing_deg and gain_dB lists of one length (≥ 2)', s
            )
        kwargs['theta_samples'] = np.radians(np.asarray(s['depointing_deg'], dtype=np.float64))
        kwargs['gain_samples'] = np.asarray(s['gain_dB'], dtype=np.float64)
    if kind in ('sinc2_gain', 'gaussian_gain'):
        kwargs['max_gain_dB'] = r.number('max_gain_dB') if 'max_gain_dB' in table else 0.0
        kwargs['theta0_rad'] = r.angle('theta0_deg')
    if kind == 'cardan':
        try:
            kwargs['order'] = CardanOrder(table.get('order'))
        except ValueError:
            raise r.fail(
                'order', f'one of {[o.value for o in CardanOrder]}', table.get('order')
            ) from None
        try:
            kwargs['angle'] = CardanAngle(table.get('angle'))
        except ValueError:
            raise r.fail('angle', 'one of roll, pitch, yaw', table.get('angle')) from None
        try:
            kwargs['base'] = CardanBase(table.get('base', 'geocentric'))
        except ValueError:
            raise r.fail(
                'base', f'one of {[b.value for b in CardanBase]}', table.get('base')
            ) from None
    try:
        return cls(**kwargs)
    except (ValueError, FrameError) as err:
        raise r.fail('type', f'a consistent {kind} sensor', str(err)) from err


def load_sensors(path: Path | str) -> dict[str, Sensor]:
    """Read every ``[sensors.NAME]`` table of a TOML file.

    Raises:
        SensorConfigError: On a TOML syntax error (with its line) or any bad sensor key.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding='utf-8'))
    except tomllib.TOMLDecodeError as err:
        raise SensorConfigError(path, '*', 'TOML', 'valid TOML', str(err)) from err
    tables = doc.get('sensors', {})
    if not isinstance(tables, dict):
        raise SensorConfigError(
            path, '*', 'sensors', 'a table of sensor tables', type(tables).__name__
        )
    return {name: sensor_from_table(name, table, path) for name, table in tables.items()}


__all__ = ['load_sensors', 'sensor_from_table']
