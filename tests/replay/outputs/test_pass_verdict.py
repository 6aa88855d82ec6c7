"""The report's verdict: each finding judged by its yardstick, on summaries written by hand."""

from __future__ import annotations

from replay.outputs.pass_verdict import verdict


def _doc(events=(), truth_inside=0.998, prediction_max=0.2, warnings=()):
    stats = lambda mx: {'count': 10, 'rms': mx / 2, 'max': mx, 'p95': mx * 0.9}  # noqa: E731
    return {
        'events': [{'kind': k, 'severity': s} for k, s in events],
        'comparisons': {
            'truth': {'angle_deg': stats(0.01), 'inside_3sigma': truth_inside},
            'prediction': {'angle_deg': stats(prediction_max), 'inside_3sigma': 0.01},
        },
        'gyro_bias': {
            'initial_rad_s': [1e-5, 0, 0],
            'final_rad_s': [2e-5, 0, 0],
            'final_3sigma_rad_s': [1e-6] * 3,
            'steps': [{}],
        },
        'pass': {'warnings': list(warnings)},
    }


def test_a_clean_consistent_pass_within_its_requirement_is_all_ok_or_info():
    lines = verdict(_doc(), pointing_limit_deg=0.5)
    assert [level for level, _ in lines] == ['ok', 'ok', 'ok', 'info']
    assert 'within the pointing requirement of 0.5°' in lines[2][1]
    assert '+20.00 ± 1.00' in lines[3][1] and '1 step found' in lines[3][1]


def test_each_finding_is_flagged_by_its_own_yardstick():
    doc = _doc(
        events=[('bias_step', 'alarm'), ('sensor_dropout', 'warning'), ('stuck_sensor', 'alarm')],
        truth_inside=0.9, prediction_max=0.8, warnings=['pass.bin: byte 12: …'],
    )  # fmt: skip
    by_level = verdict(doc, pointing_limit_deg=0.5)
    assert by_level[0] == (
        'alarm',
        'Events: 2 alarms, 1 warning (the worst: bias_step, stuck_sensor).',
    )
    assert 'not consistent' in by_level[1][1] and by_level[1][0] == 'warning'
    assert 'beyond the pointing requirement' in by_level[2][1]
    assert by_level[-1] == ('warning', 'Reading the pass: 1 loss or doubt (listed below).')
