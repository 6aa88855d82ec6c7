"""A replay's outputs are one set: a manifest written last lists every file with its hash;
a run killed midway leaves no manifest, a file from another run does not match it, and the
temporaries a killed run left are swept by the next."""

import json

import pytest

from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.outputs.output_set import MANIFEST, begin_output_set, check_output_set
from replay.outputs.replay_outputs import write_outputs
from replay.simulation.pass_writer import write_pass


@pytest.fixture(scope='module')
def short_replay(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('set')
    log, mission, _ = write_pass('leo', tmp / 'p.mcap', duration_s=300.0, planted=())
    return tmp, run_replay(load_replay_inputs(log, mission))


def test_the_manifest_lists_the_set_and_the_summary_its_run(short_replay):
    tmp, res = short_replay
    out = tmp / 'out'
    written = write_outputs(res, out)
    manifest = json.loads((out / MANIFEST).read_text())
    assert set(manifest['files']) == {p.name for p in written.values()}
    assert json.loads((out / 'summary.json').read_text())['run_id'] == manifest['run_id']
    assert check_output_set(out) == []


def test_a_file_of_another_run_and_a_missing_manifest_are_named(short_replay):
    tmp, res = short_replay
    a, b = tmp / 'a', tmp / 'b'
    write_outputs(res, a)
    write_outputs(res, b)
    (a / 'report.html').write_bytes((b / 'report.html').read_bytes() + b' ')
    problems = check_output_set(a)
    assert len(problems) == 1 and 'report.html' in problems[0] and 'another run' in problems[0]
    (a / MANIFEST).unlink()
    assert 'did not finish' in check_output_set(a)[0]


def test_a_killed_run_leaves_no_manifest_and_its_temporaries_are_swept(short_replay, monkeypatch):
    tmp, res = short_replay
    out = tmp / 'killed'
    write_outputs(res, out)
    stale = out / '.replay.mcap.abc123.tmp'
    stale.write_bytes(b'half')
    import replay.outputs.replay_outputs as ro

    def killed(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ro, 'write_attitude_aem', killed)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(res, out)
    assert not (out / MANIFEST).exists() and not stale.exists()
    assert 'did not finish' in check_output_set(out)[0]
    assert begin_output_set(out) == []
