"""Every table and key a mission file may hold: type, unit, range, default, meaning.

The data ``mission_schema`` checks a mission file against, ``docs/mission-file.md``
prints, and ``marmotte draft-mission`` writes above each key.
"""

from __future__ import annotations

import math

from replay.analysis.mission_key_types import (
    LARGEST,
    Key,
    Table,
    angle_sigma_key,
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
TARGETS = ('sun', 'magnetic_field', 'nadir', 'direction')
LAWS = ('nadir', 'lvlh', 'qsw', 'inertial', 'bois')

TABLES: tuple[Table, ...] = (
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
    Table(
        'filter',
        'The MEKF: the gyro, its noise model, the gate.',
        (
            plain_key('gyro', 'stream', 'The gyro stream (body rates, rad/s)', 'required'),
            choice_key(
                'gyro_sample',
                'What a gyro sample is: the mean rate over the interval that starts at its '
                'epoch, the one that ends there (most IMUs), or the rate at its epoch',
                ('interval_start', 'interval_end', 'instant'),
                'interval_start',
            ),
            number_key(
                'gyro_noise', 'Angle random walk σ_g', 'rad/√s', '1e-3', 0.0, 1.0, lo_open=True
            ),
            number_key(
                'bias_walk', 'Bias random walk σ_b', 'rad/s/√s', '1e-5', 0.0, 1.0, lo_open=True
            ),
            angle_sigma_key('initial_attitude_sigma', '1σ of the initial attitude', '0.1'),
            number_key(
                'initial_bias_sigma',
                '1σ of the initial gyro bias',
                'rad/s',
                '0.01',
                0.0,
                1.0,
                lo_open=True,
            ),
            number_key(
                'gate_probability',
                'χ² gate: a reading beyond this quantile of its innovation is rejected',
                '-',
                '0.999',
                0.0,
                1.0,
                lo_open=True,
                hi_open=True,
            ),
            number_key(
                'reinit_after_s',
                'Restart from a deterministic attitude after this long with no reading accepted',
                's',
                'never',
                0.0,
                1e9,
                lo_open=True,
            ),
            plain_key(
                'scale_factor',
                'bool',
                "Also estimate the gyro's three scale-factor errors",
                'false',
            ),
            plain_key(
                'misalignment', 'bool', "Also estimate the gyro's six misalignments", 'false'
            ),
            plain_key(
                'estimate_misalignment',
                'bool',
                "Filter the pass again with each vector sensor's "
                'estimated misalignment taken out (always estimated and reported)',
                'false',
            ),
            number_key(
                'initial_scale_sigma',
                '1σ of the initial scale-factor errors',
                '-',
                '1e-3',
                0.0,
                1.0,
                lo_open=True,
            ),
            angle_sigma_key(
                'initial_misalignment_sigma', '1σ of the initial misalignments', '1e-3'
            ),
            number_key(
                'lockout_s',
                'Test the drift hypothesis when the most precise sensor has been '
                'rejected this long (a filter_lockout event)',
                's',
                '30',
                0.0,
                1e9,
                lo_open=True,
            ),
        ),
    ),
    Table('filter.sensors', 'The sensors the filter reads, one table each, named as their stream.'),
    Table(
        'filter.sensors.*',
        'One sensor the filter reads: a direction, two dihedral angles or a quaternion.',
        (
            choice_key(
                'kind',
                'vector (a direction in body axes), dihedral_pair (two angles of one '
                'target) or quaternion (an attitude)',
                ('vector', 'dihedral_pair', 'quaternion'),
                'required',
            ),
            choice_key(
                'target',
                'What a vector or dihedral pair sees',
                TARGETS,
                'required (not quaternion)',
            ),
            angle_sigma_key('sigma', '1σ of a reading (across the boresight for a quaternion)'),
            angle_sigma_key('roll_sigma', 'A quaternion: 1σ about the boresight', 'sigma'),
            plain_key('direction', 'unit_vector3', 'target = "direction": the GCRF direction seen'),
            plain_key(
                'eclipses', 'bool', 'No reading in eclipse is expected, not a dropout', 'false'
            ),
            plain_key(
                'boresight',
                'unit_vector3',
                'Boresight in body axes (Sun exclusion, field of view, roll_sigma)',
            ),
            number_key(
                'sun_exclusion_deg',
                'Blinded with the Sun this close to the boresight',
                'deg',
                'none',
                0.0,
                180.0,
                lo_open=True,
            ),
            number_key(
                'disturbance_threshold',
                "Reject readings whose norm departs this much from the stream's median (relative)",
                '-',
                'none',
                0.0,
                1e3,
                lo_open=True,
            ),
            plain_key(
                'sensitive_axes', 'vector3_pair', 'dihedral_pair: the two sensitive axes, body axes'
            ),
            plain_key(
                'zero_references',
                'vector3_pair',
                'dihedral_pair: the two zero references, body axes',
            ),
            number_key(
                'field_of_view_deg',
                'Half-angle of the field about the boresight',
                'deg',
                'none',
                0.0,
                180.0,
                lo_open=True,
            ),
        ),
    ),
    Table(
        'prediction',
        "The attitude the mission predicts: a law, Bois's theory, an AEM, or a timeline.",
        (
            choice_key('law', 'The attitude law', LAWS, 'none (or aem, or timeline)'),
            file_key(
                'aem', 'AEM', 'A CCSDS AEM file of predicted attitude, relative to the mission file'
            ),
            file_key(
                'timeline',
                'attitude timeline',
                'An attitude timeline: legs of laws joined by slews, relative to the mission file '
                '(docs/attitude-timeline.md)',
            ),
            plain_key(
                'body_from_gcrf', 'quaternion', 'law = "inertial": the fixed attitude (x, y, z, w)'
            ),
            plain_key(
                'body_from_local',
                'quaternion',
                'law = "nadir", "lvlh" or "qsw": the body\'s constant '
                'offset from the local orbital frame (x, y, z, w)',
                '[0, 0, 0, 1]',
            ),
            Key('order', 'integer', 'law = "bois": the order of the theory', '-', '1', 1, 2),
            choice_key('torque', 'law = "bois": the torque model', ('hipparcos',), 'hipparcos'),
            plain_key(
                'inertia_kg_m2',
                'positive_vector3',
                'law = "bois": principal inertias A, B, C',
                unit='kg.m^2',
            ),
            number_key(
                'spin_rate_rad_s', 'law = "bois": the spin rate', 'rad/s', 'none', -10.0, 10.0
            ),
            plain_key('epoch', 'utc', 'law = "bois": the theory\'s epoch, ISO-8601 UTC'),
            number_key('gamma_bar_rad', 'law = "bois": γ̄', 'rad', '0', -2 * math.pi, 2 * math.pi),
            number_key('n_gamma1_rad_s', 'law = "bois": n_γ1', 'rad/s', '0', -10.0, 10.0),
            plain_key(
                'gcrf_from_oxyz',
                'quaternion',
                'law = "bois": the theory\'s frame in GCRF (x, y, z, w)',
                '[0, 0, 0, 1]',
            ),
        ),
    ),
    Table(
        'events',
        'Event thresholds.',
        (
            number_key(
                'pointing_error_deg',
                'Pointing error against the prediction reported above this',
                'deg',
                '0.5',
                0.0,
                180.0,
                lo_open=True,
            ),
            number_key(
                'transition_late_s',
                'With a timeline: a slew that started further than this from its plan is reported',
                's',
                '5',
                0.0,
                3600.0,
                lo_open=True,
            ),
            number_key(
                'bias_step_rad_s',
                'Gyro bias steps reported above this',
                'rad/s',
                '5e-5',
                0.0,
                1.0,
                lo_open=True,
            ),
            number_key(
                'bias_window_s', 'Window of the bias-step test', 's', '60', 0.0, 1e6, lo_open=True
            ),
            number_key(
                'dropout_factor',
                'A stream silent this many nominal periods is a dropout',
                '-',
                '5',
                1.0,
                1e6,
                lo_open=True,
            ),
            number_key(
                'time_jump_s',
                'A jump of the log clock reported above this',
                's',
                '0.2',
                0.0,
                1e6,
                lo_open=True,
            ),
            Key(
                'stuck_samples',
                'integer',
                'This many identical readings are a stuck sensor',
                '-',
                '10',
                2,
                1e9,
            ),
            Key(
                'burst_count',
                'integer',
                'This many rejected readings in burst_window_s are a burst',
                '-',
                '5',
                1,
                1e9,
            ),
            number_key(
                'burst_window_s', 'Window of the burst count', 's', '10', 0.0, 1e6, lo_open=True
            ),
            number_key(
                'rate_step_rad_s',
                'Body-rate steps away from the prediction reported above this (0: off)',
                'rad/s',
                '0',
                0.0,
                10.0,
            ),
            Key(
                'ambiguity_samples',
                'integer',
                'Runs of this many ambiguous three-setpoint solutions are reported',
                '-',
                '3',
                1,
                1e9,
            ),
            number_key(
                'branch_change_deg',
                'A three-setpoint solution jumping this much is a branch change',
                'deg',
                '5',
                0.0,
                180.0,
                lo_open=True,
            ),
        ),
    ),
    Table(
        'compare',
        'Attitude streams of the log compared with the smoothed attitude.',
        (
            plain_key('truth', 'stream', "A true attitude (a simulation's)"),
            plain_key('onboard', 'stream', "The spacecraft's own estimate"),
        ),
    ),
    Table(
        'plan',
        'A rendezvous guidance plan and the relative navigation to compare with it.',
        (
            file_key(
                'file',
                'guidance plan',
                'The plan (marmotte plan), relative to the mission file',
                'required',
            ),
            plain_key(
                'navigation',
                'stream',
                "Relative navigation: position, velocity in the target's LVLH",
                'required',
            ),
            number_key(
                'sigma_position_m',
                'Navigation 1σ per position component',
                'm',
                '1',
                0.0,
                1e7,
                lo_open=True,
            ),
            number_key(
                'sigma_velocity_m_s',
                'Navigation 1σ per velocity component',
                'm/s',
                '0.01',
                0.0,
                1e4,
                lo_open=True,
            ),
            number_key(
                'misexecution_fraction',
                'Relative Δv error reported as a mis-executed impulse',
                '-',
                '0.02',
                0.0,
                10.0,
                lo_open=True,
            ),
            number_key(
                'misexecution_angle_deg',
                'Δv direction error reported as a mis-executed impulse',
                'deg',
                '2',
                0.0,
                180.0,
                lo_open=True,
            ),
        ),
    ),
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
