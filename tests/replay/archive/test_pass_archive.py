"""``marmotte archive`` and ``marmotte trend`` on a simulated series of passes with a bad one.

The catalog is checked against replaying each pass in this process, read back from Parquet
and from SQLite, and the trend against the drift the simulator planted.
"""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pyarrow.parquet as pq
import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.archive.pass_archive import archive, input_digest, pass_row
from replay.outputs.replay_outputs import summary
from replay.simulation.pass_writer import write_leo_series

pytestmark = pytest.mark.slow

DRIFT = (4e-6, -2e-6, 1e-6)  # rad/s per pass


@pytest.fixture(scope='module')
def series(tmp_path_factory):
    d = tmp_path_factory.mktemp('archive')
    # the acceptance's 20 passes: 19 good ones and a corrupt file
    passes, mission, biases = write_leo_series(
        d / 'passes', 19, duration_s=300.0, bias_drift_rad_s=DRIFT
    )
    (d / 'passes' / 'broken.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00garbage' * 64)
    report = archive(d / 'passes', mission, d / 'catalog', workers=2)
    return d, passes, mission, biases, report


def test_every_good_pass_is_replayed_and_the_bad_one_reported(series):
    d, passes, _, _, report = series
    assert report.count('replayed') == 19 and report.count('failed') == 1
    assert 'broken.mcap' in report.errors['broken.mcap']
    rows = {r['pass']: r for r in pq.read_table(d / 'catalog' / 'passes.parquet').to_pylist()}
    assert rows['broken.mcap']['status'] == 'failed' and rows['broken.mcap']['error']
    assert all(rows[p.name]['status'] == 'replayed' for p in passes)
    assert (d / 'catalog' / 'passes' / passes[0].name / 'report.html').exists()


def test_catalog_rows_are_those_of_replaying_each_pass_alone(series):
    d, passes, mission, _, _ = series
    rows = {r['pass']: r for r in pq.read_table(d / 'catalog' / 'passes.parquet').to_pylist()}
    for p in passes:
        alone = pass_row(
            json.loads(json.dumps(summary(run_replay(load_replay_inputs(p, mission)))))
        )
        got = {k: rows[p.name][k] for k in alone}
        assert got == alone


def test_a_second_run_with_nothing_changed_does_no_work(series):
    d, _, mission, _, _ = series
    again = archive(d / 'passes', mission, d / 'catalog', workers=2)
    assert again.replayed_now == 0
    assert again.count('skipped') == 19 and again.unchanged_failures == ['broken.mcap']

    # the same catalog, from the stored summaries
    def strip(rows):
        return [{k: v for k, v in r.items() if k != 'status'} for r in rows]

    assert strip(again.rows) == strip(series[4].rows)


def test_sqlite_index_holds_the_same_tables(series):
    d, _passes, _, _, _ = series
    with sqlite3.connect(d / 'catalog' / 'catalog.sqlite') as con:
        n, failed = con.execute("SELECT count(*), sum(status = 'failed') FROM passes").fetchone()
        x = [
            r[0]
            for r in con.execute(
                'SELECT bias_final_x_rad_s FROM passes WHERE status != ? ORDER BY start_ns',
                ('failed',),
            )
        ]
    con.close()
    assert (n, failed) == (20, 1)
    parquet = sorted(
        (
            r
            for r in pq.read_table(d / 'catalog' / 'passes.parquet').to_pylist()
            if r['status'] != 'failed'
        ),
        key=lambda r: r['start_ns'],
    )
    assert x == [r['bias_final_x_rad_s'] for r in parquet]


def test_trend_shows_the_planted_bias_drift(series, capsys):
    from replay.cli import main

    d, _, _, biases, _ = series
    assert main(['trend', str(d / 'catalog')]) == 0
    page = (d / 'catalog' / 'trend.html').read_text()
    from replay.outputs.linked_plots import plotly_js

    assert 'gyro bias at the end of each pass' in page
    assert 'http' not in page.replace(plotly_js(), '')  # plotly.js inlined, nothing fetched
    assert 'broken.mcap' in page  # the failure is listed
    rows = sorted(
        (
            r
            for r in pq.read_table(d / 'catalog' / 'passes.parquet').to_pylist()
            if r['status'] != 'failed'
        ),
        key=lambda r: r['start_ns'],
    )
    k = np.arange(len(rows))
    for i, axis in enumerate('xyz'):
        est = np.array([r[f'bias_final_{axis}_rad_s'] for r in rows])
        slope = np.polyfit(k, est, 1)[0]
        with capsys.disabled():
            print(
                f'\nbias {axis}: trend {slope * 1e6:+.2f} µrad/s per pass (planted {DRIFT[i] * 1e6:+.2f})'
            )
        assert slope == pytest.approx(DRIFT[i], abs=1.5e-6)
    truth = np.array(biases)
    assert np.allclose(truth[1:] - truth[:-1], DRIFT)


def test_only_a_changed_pass_is_replayed(series):
    from replay.simulation.pass_simulation import LeoScenario
    from replay.simulation.pass_writer import write_scenario

    d, passes, mission, _, _ = series
    before = input_digest(passes[2], mission)
    first = LeoScenario()
    sc = LeoScenario(start=first.start, duration_s=300.0, planted=(), seed=999)
    write_scenario(sc, d / 'new' / passes[2].name)
    passes[2].write_bytes((d / 'new' / passes[2].name).read_bytes())
    assert input_digest(passes[2], mission) != before
    third = archive(d / 'passes', mission, d / 'catalog', workers=1)
    assert third.replayed_now == 1 and third.outcomes[passes[2].name] == 'replayed'
    assert third.count('skipped') == 18


def test_command_line_series_archive_and_trend(tmp_path, capsys):
    from replay.cli import main

    assert (
        main(['simulate', 'leo', '--series', '2', '--duration', '300', '-o', str(tmp_path / 'p')])
        == 0
    )
    catalog = tmp_path / 'c'
    args = ['archive', str(tmp_path / 'p'), '--config', str(tmp_path / 'p' / 'series.mission.toml')]
    assert main([*args, '--out', str(catalog), '--workers', '1', '--quiet']) == 0
    out = capsys.readouterr().out
    assert '2 passes: 2 replayed, 0 unchanged, 0 failed' in out
    (tmp_path / 'p' / 'bad.mcap').write_bytes(b'not an mcap at all')
    assert main([*args, '--out', str(catalog), '--workers', '1', '--quiet']) == 1  # one failed
    out = capsys.readouterr().out
    assert '3 passes: 1 replayed, 2 unchanged, 1 failed' not in out  # the bad one alone ran
    assert '3 passes: 0 replayed, 2 unchanged, 1 failed' in out and 'failed: bad.mcap' in out
    assert main(['trend', str(catalog), '-o', str(tmp_path / 't.html')]) == 0
    page = (tmp_path / 't.html').read_text()
    figures = json.loads(page.split('id="figures">', 1)[1].split('</script>', 1)[0])
    assert len(figures) >= 4 and all(len(f['data'][0]['x']) == 2 for f in figures)  # 2 passes
