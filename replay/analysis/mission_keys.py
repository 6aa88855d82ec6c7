"""Every table and key a mission file may hold: type, unit, range, default, meaning.

The data ``mission_schema`` checks a mission file against, ``docs/mission-file.md``
prints, and ``marmotte draft-mission`` writes above each key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Numbers beyond this magnitude are refused where a key has no tighter bound: nothing a
#: mission states is this large, and 1e308 overflows the first product it enters.
LARGEST = 1e12
R_EARTH_KM = 6378.137


@dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes:
        name: The key.
        kind: Its type: ``number``, ``integer``, ``bool``, ``string``, ``choice``, ``stream``
            (a ``[streams.*]`` name), ``field`` (a field path or a list of them), ``utc``
            (ISO-8601), ``vector3``, ``unit_vector3``, ``quaternion`` (x, y, z, w, unit),
            ``positive_vector3``, ``vector3_pair``, ``lines2`` (two strings), ``names3``
            (three strings), ``file`` (a regular file relative to the mission file, within
            the size limit of its kind ``what``).
        doc: What it means (one line; the reference and the drafted files print it).
        unit: Its unit (``-`` for none).
        default: The default as documented (``required``, or ``none``: absent means off).
        low, high: Its range (``low_open``/``high_open``: the bound excluded).
        choices: For ``choice``: the values accepted.
    """

    name: str
    kind: str
    doc: str
    unit: str = '-'
    default: str = 'none'
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    what: str = ''  # for ``file``: the kind of file (``ingest.input_files.LIMITS``)

    @property
    def required(self) -> bool:
        """The table is incomplete without it."""
        return self.default == 'required'

    def range_text(self) -> str:
        """``(0, 1)``, ``[0, 180]``, ``> 0``: the range as the reference prints it."""
        if self.low is None and self.high is None:
            return ''
        if self.high is None:
            return f'{">" if self.low_open else "≥"} {self.low:g}'
        if self.low is None:
            return f'{"<" if self.high_open else "≤"} {self.high:g}'
        left, right = '(' if self.low_open else '[', ')' if self.high_open else ']'
        return f'{left}{self.low:g}, {self.high:g}{right}'


@dataclass(frozen=True)
class Table:
    """One table (``streams.*``: any name) and its keys."""

    name: str
    doc: str
    keys: tuple[Key, ...] = ()
    checked_by: str = ''  # another module checks its keys

    def key(self, name: str) -> Key | None:
        """The key called ``name``, or None."""
        return next((k for k in self.keys if k.name == name), None)


def _n(name, doc, unit='-', default='none', low=None, high=None, lo_open=False, hi_open=False):
    return Key(name, 'number', doc, unit, default, low, high, lo_open, hi_open)


def _sigma(name: str, doc: str, default: str = 'required', unit: str = 'rad') -> Key:
    return _n(name, doc, unit, default, 0.0, math.pi, lo_open=True)


def _c(name: str, doc: str, choices: tuple[str, ...], default: str = 'none') -> Key:
    return Key(name, 'choice', doc, '-', default, choices=choices)


def _k(name: str, kind: str, doc: str, default: str = 'none', unit: str = '-') -> Key:
    return Key(name, kind, doc, unit, default)


def _f(name: str, what: str, doc: str, default: str = 'none') -> Key:
    return Key(name, 'file', doc, '-', default, what=what)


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
            _k(
                'name',
                'string',
                "The mission's name (the outputs' OBJECT_NAME without object_name)",
                'the file name',
            ),
            _c(
                'time_basis',
                'Default time basis of every stream: the log time, the publish time '
                'or the message header',
                TIME_BASES,
                'log',
            ),
            _k('description', 'string', 'One line on the pass (the report prints it)'),
            _k(
                'object_name',
                'string',
                "The spacecraft's name in the AEM header",
                'the name, upper case',
            ),
            _k(
                'object_id',
                'string',
                "The spacecraft's international designator in the AEM header",
                'UNKNOWN',
            ),
            _k(
                'body_frame',
                'string',
                "The body frame's name in the log's /tf_static (sensor frames are turned into it)",
                "base_link, else the tree's root",
            ),
        ),
    ),
    Table('streams', 'The measurement streams, one table each.'),
    Table(
        'streams.*',
        'One measurement stream: a topic and the fields it is read from, in SI '
        'after the unit conversion.',
        (
            _k('topic', 'string', 'The topic (channel) of the log', 'required'),
            _k(
                'field',
                'field',
                'A field (all its leaves) or a list of fields of the message',
                'required',
            ),
            _c(
                'unit',
                'The unit the values are recorded in (converted to SI on read)',
                UNITS,
                'SI as recorded',
            ),
            _k('frame', 'string', 'The frame the values are in', 'header.frame_id'),
            _c(
                'time_basis',
                'Which recorded time indexes the stream',
                TIME_BASES,
                '[mission] time_basis',
            ),
            _c(
                'convention',
                'An attitude stream: what its quaternion rotates (auto: decided from the gyro)',
                ('auto', 'body_from_gcrf', 'gcrf_from_body'),
                'auto',
            ),
            _c(
                'scalar',
                'A quaternion read as four array numbers: where the scalar is',
                ('first', 'last'),
                'named x, y, z, w, else auto',
            ),
        ),
    ),
    Table(
        'orbit',
        'Where the spacecraft is: exactly one of tle, oem, elements, stream.',
        (
            _k('tle', 'lines2', 'Two TLE lines (SGP4, TEME to GCRF)'),
            _f('oem', 'OEM', 'A CCSDS OEM (KVN) file, relative to the mission file'),
            _k(
                'stream',
                'stream',
                'A position/velocity stream of the log (6 columns: position, '
                'velocity; or position only with velocity_stream)',
            ),
            _k(
                'velocity_stream',
                'stream',
                "The velocity stream, when the position's has 3 columns",
            ),
            _c(
                'frame',
                "The stream's frame: GCRF, or ITRF (Earth-fixed; velocity relative to the Earth)",
                ('gcrf', 'itrf'),
                'gcrf',
            ),
            _n(
                'extrapolate_s',
                'How far past the first and last samples (stream or OEM) the orbit '
                'is propagated (two-body + J2)',
                's',
                '60',
                0.0,
                86400.0,
            ),
            _n(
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
            _k('epoch', 'utc', "The elements' epoch, ISO-8601 UTC", 'required'),
            _n('a_km', 'Semi-major axis', 'km', 'required', R_EARTH_KM, 1e7, lo_open=True),
            _n('e', 'Eccentricity', '-', 'required', 0.0, 1.0, hi_open=True),
            _n('i_deg', 'Inclination', 'deg', 'required', 0.0, 180.0),
            _n(
                'raan_deg',
                'Right ascension of the ascending node',
                'deg',
                'required',
                -360.0,
                360.0,
            ),
            _n('argp_deg', 'Argument of perigee', 'deg', 'required', -360.0, 360.0),
            _n('mean_anomaly_deg', 'Mean anomaly', 'deg', 'required', -360.0, 360.0),
        ),
    ),
    Table(
        'filter',
        'The MEKF: the gyro, its noise model, the gate.',
        (
            _k('gyro', 'stream', 'The gyro stream (body rates, rad/s)', 'required'),
            _c(
                'gyro_sample',
                'What a gyro sample is: the mean rate over the interval that starts at its '
                'epoch, the one that ends there (most IMUs), or the rate at its epoch',
                ('interval_start', 'interval_end', 'instant'),
                'interval_start',
            ),
            _n('gyro_noise', 'Angle random walk σ_g', 'rad/√s', '1e-3', 0.0, 1.0, lo_open=True),
            _n('bias_walk', 'Bias random walk σ_b', 'rad/s/√s', '1e-5', 0.0, 1.0, lo_open=True),
            _sigma('initial_attitude_sigma', '1σ of the initial attitude', '0.1'),
            _n(
                'initial_bias_sigma',
                '1σ of the initial gyro bias',
                'rad/s',
                '0.01',
                0.0,
                1.0,
                lo_open=True,
            ),
            _n(
                'gate_probability',
                'χ² gate: a reading beyond this quantile of its innovation is rejected',
                '-',
                '0.999',
                0.0,
                1.0,
                lo_open=True,
                hi_open=True,
            ),
            _n(
                'reinit_after_s',
                'Restart from a deterministic attitude after this long with no reading accepted',
                's',
                'never',
                0.0,
                1e9,
                lo_open=True,
            ),
            _k(
                'scale_factor',
                'bool',
                "Also estimate the gyro's three scale-factor errors",
                'false',
            ),
            _k('misalignment', 'bool', "Also estimate the gyro's six misalignments", 'false'),
            _k(
                'estimate_misalignment',
                'bool',
                "Filter the pass again with each vector sensor's "
                'estimated misalignment taken out (always estimated and reported)',
                'false',
            ),
            _n(
                'initial_scale_sigma',
                '1σ of the initial scale-factor errors',
                '-',
                '1e-3',
                0.0,
                1.0,
                lo_open=True,
            ),
            _sigma('initial_misalignment_sigma', '1σ of the initial misalignments', '1e-3'),
            _n(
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
            _c(
                'kind',
                'vector (a direction in body axes), dihedral_pair (two angles of one '
                'target) or quaternion (an attitude)',
                ('vector', 'dihedral_pair', 'quaternion'),
                'required',
            ),
            _c(
                'target',
                'What a vector or dihedral pair sees',
                TARGETS,
                'required (not quaternion)',
            ),
            _sigma('sigma', '1σ of a reading (across the boresight for a quaternion)'),
            _sigma('roll_sigma', 'A quaternion: 1σ about the boresight', 'sigma'),
            _k('direction', 'unit_vector3', 'target = "direction": the GCRF direction seen'),
            _k('eclipses', 'bool', 'No reading in eclipse is expected, not a dropout', 'false'),
            _k(
                'boresight',
                'unit_vector3',
                'Boresight in body axes (Sun exclusion, field of view, roll_sigma)',
            ),
            _n(
                'sun_exclusion_deg',
                'Blinded with the Sun this close to the boresight',
                'deg',
                'none',
                0.0,
                180.0,
                lo_open=True,
            ),
            _n(
                'disturbance_threshold',
                "Reject readings whose norm departs this much from the stream's median (relative)",
                '-',
                'none',
                0.0,
                1e3,
                lo_open=True,
            ),
            _k(
                'sensitive_axes', 'vector3_pair', 'dihedral_pair: the two sensitive axes, body axes'
            ),
            _k(
                'zero_references',
                'vector3_pair',
                'dihedral_pair: the two zero references, body axes',
            ),
            _n(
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
        "The attitude the mission predicts: a law, Bois's theory, or an AEM.",
        (
            _c('law', 'The attitude law', LAWS, 'none (or aem)'),
            _f(
                'aem', 'AEM', 'A CCSDS AEM file of predicted attitude, relative to the mission file'
            ),
            _k('body_from_gcrf', 'quaternion', 'law = "inertial": the fixed attitude (x, y, z, w)'),
            _k(
                'body_from_local',
                'quaternion',
                'law = "nadir", "lvlh" or "qsw": the body\'s constant '
                'offset from the local orbital frame (x, y, z, w)',
                '[0, 0, 0, 1]',
            ),
            Key('order', 'integer', 'law = "bois": the order of the theory', '-', '1', 1, 2),
            _c('torque', 'law = "bois": the torque model', ('hipparcos',), 'hipparcos'),
            _k(
                'inertia_kg_m2',
                'positive_vector3',
                'law = "bois": principal inertias A, B, C',
                unit='kg.m^2',
            ),
            _n('spin_rate_rad_s', 'law = "bois": the spin rate', 'rad/s', 'none', -10.0, 10.0),
            _k('epoch', 'utc', 'law = "bois": the theory\'s epoch, ISO-8601 UTC'),
            _n('gamma_bar_rad', 'law = "bois": γ̄', 'rad', '0', -2 * math.pi, 2 * math.pi),
            _n('n_gamma1_rad_s', 'law = "bois": n_γ1', 'rad/s', '0', -10.0, 10.0),
            _k(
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
            _n(
                'pointing_error_deg',
                'Pointing error against the prediction reported above this',
                'deg',
                '0.5',
                0.0,
                180.0,
                lo_open=True,
            ),
            _n(
                'bias_step_rad_s',
                'Gyro bias steps reported above this',
                'rad/s',
                '5e-5',
                0.0,
                1.0,
                lo_open=True,
            ),
            _n('bias_window_s', 'Window of the bias-step test', 's', '60', 0.0, 1e6, lo_open=True),
            _n(
                'dropout_factor',
                'A stream silent this many nominal periods is a dropout',
                '-',
                '5',
                1.0,
                1e6,
                lo_open=True,
            ),
            _n(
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
            _n('burst_window_s', 'Window of the burst count', 's', '10', 0.0, 1e6, lo_open=True),
            _n(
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
            _n(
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
            _k('truth', 'stream', "A true attitude (a simulation's)"),
            _k('onboard', 'stream', "The spacecraft's own estimate"),
        ),
    ),
    Table(
        'plan',
        'A rendezvous guidance plan and the relative navigation to compare with it.',
        (
            _f(
                'file',
                'guidance plan',
                'The plan (marmotte plan), relative to the mission file',
                'required',
            ),
            _k(
                'navigation',
                'stream',
                "Relative navigation: position, velocity in the target's LVLH",
                'required',
            ),
            _n(
                'sigma_position_m',
                'Navigation 1σ per position component',
                'm',
                '1',
                0.0,
                1e7,
                lo_open=True,
            ),
            _n(
                'sigma_velocity_m_s',
                'Navigation 1σ per velocity component',
                'm/s',
                '0.01',
                0.0,
                1e4,
                lo_open=True,
            ),
            _n(
                'misexecution_fraction',
                'Relative Δv error reported as a mis-executed impulse',
                '-',
                '0.02',
                0.0,
                10.0,
                lo_open=True,
            ),
            _n(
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
            _k('control', 'names3', 'The three control sensors, from [sensors.*]', 'required'),
            _k('initial_attitude_xyzw', 'quaternion', 'body_from_gcrf before the first epoch'),
            _k(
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
            _f(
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
