"""The estimation: ``[filter]`` and the sensors it reads.

One area of the mission file's keys; ``replay.analysis.mission_keys`` joins them.
"""

from __future__ import annotations

from replay.analysis.mission_key_types import (
    Table,
    angle_sigma_key,
    choice_key,
    number_key,
    plain_key,
)

TARGETS = ('sun', 'magnetic_field', 'nadir', 'direction')

FILTER_TABLES: tuple[Table, ...] = (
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
)


__all__ = ['FILTER_TABLES']
