"""The pass as read: ``[mission]``, ``[log]``, ``[streams]`` and the orbit's tables.

One area of the mission file's keys; ``replay.analysis.mission_keys`` joins them.
"""

from __future__ import annotations

from replay.analysis.mission_key_types import (
    Table,
    choice_key,
    file_key,
    number_key,
    plain_key,
)

R_EARTH_KM = 6378.137

UNITS = (
    'rad', 'rad/s', 'T', 'm', 'm/s', 'm/s^2', 's', '1', 'K', 'N.m', 'W', 'A', 'V',
    'deg', 'deg/s', 'uT', 'nT', 'mG', 'G', 'km', 'km/s', 'mm', 'g',
)  # fmt: skip
TIME_BASES = ('log', 'publish', 'header')

PASS_TABLES: tuple[Table, ...] = (
    Table(
        'mission',
        'The pass as a whole.',
        (
            plain_key(
                'name',
                'string',
                "The mission's name (the outputs' OBJECT_NAME without object_name)",
                'the file name',
            ),
            choice_key(
                'time_basis',
                'Default time basis of every stream: the log time, the publish time '
                'or the message header',
                TIME_BASES,
                'log',
            ),
            plain_key('description', 'string', 'One line on the pass (the report prints it)'),
            plain_key(
                'object_name',
                'string',
                "The spacecraft's name in the AEM header",
                'the name, upper case',
            ),
            plain_key(
                'object_id',
                'string',
                "The spacecraft's international designator in the AEM header",
                'UNKNOWN',
            ),
            plain_key(
                'body_frame',
                'string',
                "The body frame's name in the log's /tf_static (sensor frames are turned into it)",
                "base_link, else the tree's root",
            ),
        ),
    ),
    Table(
        'log',
        'A log that is not self-describing: CCSDS space packets, or a parameter table.',
        (
            file_key(
                'layout',
                'packet layout',
                'Its layout: packets (TOML, or a ccsdspy CSV) or a table ([table]), relative '
                'to the mission file (docs/packet-layouts.md, docs/parameter-tables.md)',
                "none (a table's layout is detected)",
            ),
        ),
    ),
    Table('streams', 'The measurement streams, one table each.'),
    Table(
        'streams.*',
        'One measurement stream: a topic and the fields it is read from, in SI '
        'after the unit conversion.',
        (
            plain_key(
                'topic',
                'topics',
                "The topic (channel) of the log; or a list of topics (a parameter table's "
                'parameters) combined into one vector, one column each',
                'required',
            ),
            plain_key(
                'field',
                'field',
                'A field (all its leaves) or a list of fields of the message',
                'required',
            ),
            choice_key(
                'unit',
                'The unit the values are recorded in (converted to SI on read)',
                UNITS,
                'SI as recorded',
            ),
            plain_key('frame', 'string', 'The frame the values are in', 'header.frame_id'),
            choice_key(
                'time_basis',
                'Which recorded time indexes the stream',
                TIME_BASES,
                '[mission] time_basis',
            ),
            choice_key(
                'convention',
                'An attitude stream: what its quaternion rotates (auto: decided from the gyro)',
                ('auto', 'body_from_gcrf', 'gcrf_from_body'),
                'auto',
            ),
            choice_key(
                'scalar',
                'A quaternion read as four array numbers: where the scalar is',
                ('first', 'last'),
                'named x, y, z, w, else auto',
            ),
            number_key(
                'pair_within_s',
                'Several topics: the largest distance of a paired sample to the first '
                "topic's epoch",
                's',
                '0 (equal epochs)',
                0.0,
                3600.0,
            ),
            plain_key(
                'interpolate',
                'bool',
                "Several topics: interpolate the others linearly onto the first one's epochs",
                'false',
            ),
        ),
    ),
    Table(
        'orbit',
        'Where the spacecraft is: exactly one of tle, oem, elements, stream.',
        (
            plain_key('tle', 'lines2', 'Two TLE lines (SGP4, TEME to GCRF)'),
            file_key('oem', 'OEM', 'A CCSDS OEM (KVN) file, relative to the mission file'),
            plain_key(
                'stream',
                'stream',
                'A position/velocity stream of the log (6 columns: position, '
                'velocity; or position only with velocity_stream)',
            ),
            plain_key(
                'velocity_stream',
                'stream',
                "The velocity stream, when the position's has 3 columns",
            ),
            choice_key(
                'frame',
                "The stream's frame: GCRF, or ITRF (Earth-fixed; velocity relative to the Earth)",
                ('gcrf', 'itrf'),
                'gcrf',
            ),
            number_key(
                'extrapolate_s',
                'How far past the first and last samples (stream or OEM) the orbit '
                'is propagated (two-body + J2)',
                's',
                '60',
                0.0,
                86400.0,
            ),
            number_key(
                'max_gap_s',
                'A gap between samples longer than this has no orbit (an expected '
                'outage of the sensors needing it)',
                's',
                '120 (stream), none (OEM)',
                0.0,
                1e9,
                lo_open=True,
            ),
        ),
    ),
    Table(
        'orbit.elements',
        'Osculating Keplerian elements in GCRF at an epoch, propagated with J2.',
        (
            plain_key('epoch', 'utc', "The elements' epoch, ISO-8601 UTC", 'required'),
            number_key('a_km', 'Semi-major axis', 'km', 'required', R_EARTH_KM, 1e7, lo_open=True),
            number_key('e', 'Eccentricity', '-', 'required', 0.0, 1.0, hi_open=True),
            number_key('i_deg', 'Inclination', 'deg', 'required', 0.0, 180.0),
            number_key(
                'raan_deg',
                'Right ascension of the ascending node',
                'deg',
                'required',
                -360.0,
                360.0,
            ),
            number_key('argp_deg', 'Argument of perigee', 'deg', 'required', -360.0, 360.0),
            number_key('mean_anomaly_deg', 'Mean anomaly', 'deg', 'required', -360.0, 360.0),
        ),
    ),
)


__all__ = ['PASS_TABLES']
