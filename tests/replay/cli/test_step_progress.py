"""The step progress bar: durations per step, growth past its total, silence when disabled."""

from __future__ import annotations

import time

import pytest

from replay.step_progress import StepProgress


def test_durations_per_step_and_the_bar_grows_past_its_total(capsys):
    with StepProgress('job', 1) as step:
        step('a')
        time.sleep(0.05)
        step('b')
        time.sleep(0.01)
    assert list(step.durations) == ['a', 'b']
    assert step.durations['a'] >= 0.05 and 0.01 <= step.durations['b'] < step.durations['a']
    assert step.total == 2
    err = capsys.readouterr().err
    assert 'a: 0.0' in err and 'b: 0.0' in err and 'job: done' in err


def test_disabled_prints_nothing_but_still_times(capsys):
    with StepProgress('job', 3, enabled=False) as step:
        step('a')
    assert 'a' in step.durations
    assert capsys.readouterr() == ('', '')


def _fail(step: StepProgress) -> None:
    with step:
        step('a')
        raise RuntimeError('boom')


def test_a_failing_step_is_not_counted_done():
    step = StepProgress('job', 2, enabled=False)
    with pytest.raises(RuntimeError, match='boom'):
        _fail(step)
    assert step.durations == {}


def test_replay_profile_names_every_step_and_the_peak_memory(tmp_path, capsys):
    """``replay --profile``: one line per step (the outputs included), a total, the peak RSS."""
    import re

    from replay.cli import main

    p = tmp_path / 'p.mcap'
    assert main(['simulate', 'leo', '--duration', '300', '-o', str(p), '--quiet']) == 0
    capsys.readouterr()
    mission = tmp_path / 'p.mission.toml'
    out = tmp_path / 'out'
    assert (
        main(['replay', str(p), '--config', str(mission), '-o', str(out), '--quiet', '--profile'])
        == 0
    )
    err = capsys.readouterr().err
    rows = dict(re.findall(r'^  (\S.*?)\s+([0-9.]+) s', err, re.M))
    for step in (
        'start-up (imports)',
        'read the pass',
        'filter',
        'smoother',
        'replay.mcap',
        'report.html',
        'total',
    ):
        assert step in rows, err
    total = float(rows.pop('total'))
    assert abs(sum(map(float, rows.values())) - total) < 0.01  # each line is rounded to 1 ms
    peak = re.search(r'peak resident memory ([0-9,]+) MB', err)
    assert peak
    # each step's line says the peak at its end: never decreasing, never above the final one
    steps = [float(m.replace(',', '')) for m in re.findall(r' %\s+([0-9,]+) MB$', err, re.M)]
    assert len(steps) == len(rows) - 1  # every step but the start-up
    assert steps == sorted(steps) and steps[-1] <= float(peak.group(1).replace(',', ''))
