"""``[reconstruct] feed_filter``: three geometric setpoints solved and filtered in place of the
raw readings they use, on the leo scenario's ``--three-setpoint`` option (Earth roll and pitch,
and a side two-axis sun sensor's azimuth). Without a star tracker the solutions carry the yaw
the filter otherwise gets only from the magnetometer and the coarse sun sensors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_scenario


def _truth_stats(res):
    c = res.comparisons['truth']
    lo, hi = chi2.ppf([0.025, 0.975], 3)
    inside = float(np.mean((c.nees >= lo) & (c.nees <= hi)))
    return float(np.degrees(np.sqrt(np.mean(c.angle**2)))), float(np.mean(c.nees)), inside


@pytest.mark.slow
def test_fed_solutions_are_no_worse_and_stay_consistent(tmp_path, capsys):
    sc = LeoScenario(planted=(), sensors=('gyro', 'mag', 'sun', 'earth', 'side_sun'))
    mcap, fed_mission, _ = write_scenario(sc, tmp_path / 'p.mcap')
    text = fed_mission.read_text()
    assert 'feed_filter = true' in text
    off = tmp_path / 'off.mission.toml'
    off.write_text(text.replace('feed_filter = true', 'feed_filter = false'))
    alone, fed = (run_replay(load_replay_inputs(mcap, m)) for m in (off, fed_mission))
    series = fed.setpoints.series
    solved = int(series.solved.sum())
    (rms_off, nees_off, in_off), (rms_fed, nees_fed, in_fed) = map(_truth_stats, (alone, fed))
    with capsys.disabled():
        print(
            f'\n{solved:,} solutions fed (of {len(series):,} Earth-sensor epochs): truth RMS '
            f'{rms_fed:.5f}° against {rms_off:.5f}° unfed; mean NEES {nees_fed:.2f} ({nees_off:.2f}),'
            f' {100 * in_fed:.1f} % of epochs inside the 95 % interval ({100 * in_off:.1f} %)'
        )
    assert solved > 1000  # a third of each orbit: the side sensor sees the Sun near dawn
    assert 'three_setpoint' in fed.record.decision
    assert rms_fed <= rms_off
    # the per-epoch NEES inside χ²(3)'s 95 % interval 95 % of the time; the errors are
    # correlated over ~10 s, so 54,000 epochs are some 500 independent draws: ±3 % at 3σ
    assert in_fed >= 0.92
    assert abs(nees_fed - nees_off) < 0.1 * nees_off  # the solutions add no overconfidence
    # the Earth sensor's raw readings left the filter where a solution stands, and only there
    earth = fed.record.decision['earth']
    fed_rows = fed.record.decision['three_setpoint'] >= 0
    assert not (earth[fed_rows] >= 0).any() and (earth[~fed_rows] >= 0).sum() > 5000
    # the observability channel, in replay.mcap and in the Foxglove layout beside it
    import json

    from mcap.reader import make_reader

    from replay.outputs.foxglove_layout import named_topics
    from replay.outputs.replay_outputs import write_outputs

    out = tmp_path / 'out'
    write_outputs(fed, out)
    with (out / 'replay.mcap').open('rb') as f:
        stats = make_reader(f).get_summary()
    counts = {
        stats.channels[cid].topic: n for cid, n in stats.statistics.channel_message_counts.items()
    }
    assert counts['/three_setpoint'] == len(series)
    layout = json.loads((out / 'foxglove-layout.json').read_text())
    channels = {c.topic for c in stats.channels.values()}
    assert '/three_setpoint' in named_topics(layout) <= channels


def test_a_control_that_reads_nothing_leaves_the_replay_whole(tmp_path, capsys):
    """600 s from 06:00: the side sensor never sees the Sun; the replay reports and goes on."""
    import json

    from replay.cli import main

    p = tmp_path / 'p.mcap'
    assert (
        main(['simulate', 'leo', '--three-setpoint', '--duration', '600', '-o', str(p), '--quiet'])
        == 0
    )
    out = tmp_path / 'out'
    mission = tmp_path / 'p.mission.toml'
    assert main(['replay', str(p), '--config', str(mission), '-o', str(out), '--quiet']) == 0
    err = capsys.readouterr().err
    assert 'no message on /side_sun' in err and 'Warning' not in err
    doc = json.loads((out / 'summary.json').read_text())
    counts = doc['setpoint_solutions']['status_counts']
    assert counts['solved'] == 0 and counts['ill_posed'] == doc['setpoint_solutions']['epochs']
    assert doc['comparisons']['three_setpoint']['count'] == 0


def test_interpolation_bridges_no_gap():
    from reconstruct.pass_resolution import interpolate_values

    src = np.array([0, 10, 20, 1000, 1010], dtype=np.int64)
    got = interpolate_values(
        np.array([5, 15, 500, 1000, 1005], dtype=np.int64), src, np.arange(5.0), angle=False
    )
    np.testing.assert_allclose(got, [0.5, 1.5, np.nan, 3.0, 3.5])


def test_feeding_a_law_that_integrates_the_filters_gyro_is_refused_before_any_work(tmp_path):
    from ingest.errors import MissionConfigError
    from replay.simulation.pass_writer import write_pass
    from replay.simulation.scenario_mission import leo_setpoint_tables

    path, mission, _ = write_pass('leo', tmp_path / 'p.mcap', duration_s=60.0, planted=())
    tables = leo_setpoint_tables(LeoScenario()).replace(
        'remove_filter_bias = true', 'remove_filter_bias = true\nfeed_filter = true'
    )
    mission.write_text(mission.read_text() + '\n' + tables)
    with pytest.raises(MissionConfigError, match=r'feed_filter: .*yaw_gyro reading the filter'):
        load_replay_inputs(path, mission)
