"""Every table and key a mission file may hold: type, unit, range, default, meaning.

The data ``mission_schema`` checks a mission file against, ``docs/mission-file.md``
prints, and ``marmotte draft-mission`` writes above each key. The keys are written by area
(``mission_keys_pass``, ``mission_keys_filter``, ``mission_keys_prediction``); the tables of
the three-setpoint resolution, the environment and the sensor catalogue are here.
"""

from __future__ import annotations

from replay.analysis.mission_key_types import LARGEST, Key, Table, file_key, plain_key
from replay.analysis.mission_keys_filter import FILTER_TABLES
from replay.analysis.mission_keys_pass import PASS_TABLES
from replay.analysis.mission_keys_prediction import PREDICTION_TABLES

TABLES: tuple[Table, ...] = (
    *PASS_TABLES,
    *FILTER_TABLES,
    *PREDICTION_TABLES,
    Table(
        'reconstruct',
        'The MARMOTTES three-setpoint resolution.',
        (
            plain_key(
                'control', 'names3', 'The three control sensors, from [sensors.*]', 'required'
            ),
            plain_key(
                'initial_attitude_xyzw', 'quaternion', 'body_from_gcrf before the first epoch'
            ),
            plain_key(
                'remove_filter_bias',
                'bool',
                "In a replay: subtract the filter's gyro bias from rate-gyro controls",
                'true',
            ),
            plain_key(
                'feed_filter',
                'bool',
                "In a replay: filter the solutions in place of the controls' raw readings",
                'false',
            ),
        ),
    ),
    Table(
        'environment',
        'Models of the environment.',
        (
            file_key(
                'magnetic_model',
                'magnetic model',
                'A magnetic model (.COF), relative to the mission file',
                'the bundled WMM',
            ),
        ),
    ),
    Table('sensors', 'The MARMOTTES sensor catalogue (docs/sensor-definitions.md).'),
    Table('sensors.*', 'One MARMOTTES sensor.', checked_by='sensors.catalogue'),
)
_BY_NAME = {t.name: t for t in TABLES}


def table_schema(name: str) -> Table:
    """The table called ``name`` (``streams.gyro`` → ``streams.*``)."""
    head, _, _ = name.rpartition('.')
    return _BY_NAME.get(name) or _BY_NAME[f'{head}.*']


__all__ = ['LARGEST', 'TABLES', 'Key', 'Table', 'table_schema']
