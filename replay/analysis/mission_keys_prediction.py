"""What the reconstruction is compared with: ``[prediction]``, ``[events]``, ``[compare]``, ``[plan]``.

One area of the mission file's keys; ``replay.analysis.mission_keys`` joins them.
"""

from __future__ import annotations

import math

from replay.analysis.mission_key_types import (
    Key,
    Table,
    choice_key,
    file_key,
    number_key,
    plain_key,
)

LAWS = ('nadir', 'lvlh', 'qsw', 'inertial', 'bois')

PREDICTION_TABLES: tuple[Table, ...] = (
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
        'Streams compared with the replay: attitudes with the smoothed one, the mode with a timeline.',
        (
            plain_key('truth', 'stream', "A true attitude (a simulation's)"),
            plain_key('onboard', 'stream', "The spacecraft's own estimate"),
            plain_key(
                'mode',
                'stream',
                "The onboard mode (codes or text), compared with a timeline's leg modes",
            ),
            plain_key('mode_codes', 'codes', "The mode stream's codes by name (NADIR = 1)"),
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
)


__all__ = ['PREDICTION_TABLES']
