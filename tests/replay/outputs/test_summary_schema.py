"""``summary.json`` against its documented JSON Schema (``docs/summary.schema.json``)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

jsonschema = pytest.importorskip('jsonschema')

SCHEMA = Path(__file__).resolve().parents[3] / 'docs' / 'summary.schema.json'


@pytest.fixture(scope='module')
def validator():
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.slow
def test_the_planted_pass_summary_validates(planted, validator):
    doc = json.loads(Path(planted[2]['summary']).read_text())
    errors = sorted(validator.iter_errors(doc), key=str)
    assert errors == [], errors[:3]
    assert doc['events'] and doc['expected_outages'] and doc['gyro_bias']['steps']


@pytest.mark.slow
@pytest.mark.parametrize(
    ('where', 'change'),
    [
        ('missing key', lambda d: d.pop('events')),
        ('unknown key', lambda d: d.update(extra=1)),
        ('severity', lambda d: d['events'][0].update(severity='fatal')),
        ('time as float', lambda d: d['pass'].update(start_ns=1.5)),
        ('vector length', lambda d: d['gyro_bias'].update(final_rad_s=[0.0, 0.0])),
        ('sensor kind', lambda d: next(iter(d['sensors'].values())).update(kind='lidar')),
        ('fraction', lambda d: d['comparisons']['truth'].update(inside_3sigma=1.5)),
    ],
)
def test_schema_refuses_a_broken_summary(planted, validator, where, change):
    doc = copy.deepcopy(json.loads(Path(planted[2]['summary']).read_text()))
    change(doc)
    assert list(validator.iter_errors(doc)), where


def test_a_replay_calibrating_the_gyro_reports_it_and_validates(tmp_path, validator):
    """A leo pass with ``[filter] scale_factor`` and ``misalignment``: its gyro has neither."""
    import numpy as np

    from replay.analysis.pass_replay import load_replay_inputs, run_replay
    from replay.outputs.replay_outputs import summary
    from replay.simulation.pass_writer import write_pass

    path, mission, _ = write_pass('leo', tmp_path / 'p.mcap', duration_s=900.0, planted=())
    text = mission.read_text().replace(
        '[filter]\n', '[filter]\nscale_factor = true\nmisalignment = true\n', 1
    )
    mission.write_text(text)
    res = run_replay(load_replay_inputs(path, mission))
    doc = json.loads(json.dumps(summary(res)))
    assert sorted(validator.iter_errors(doc), key=str) == []
    cal = doc['gyro_calibration']
    assert np.all(np.abs(cal['scale_factor']) <= cal['scale_factor_3sigma'])
    m, m3 = cal['misalignment_rad'], cal['misalignment_3sigma_rad']
    assert all(abs(m[k]) <= m3[k] for k in m)
    assert res.record.p.shape[1:] == (15, 15)
    assert res.comparisons['truth'].inside_3sigma > 0.99


def test_every_event_kind_raised_is_in_the_schema_and_the_docs():
    """The kinds ``Event(...)`` is built with in ``replay/``, the schema's enum, the docs' table."""
    import re

    root = Path(__file__).parents[3]
    raised = set()
    for path in (root / 'replay').rglob('*.py'):
        raised |= set(re.findall(r"Event\(\s*'([a-z_]+)'", path.read_text(encoding='utf-8')))
    schema = json.loads((root / 'docs' / 'summary.schema.json').read_text(encoding='utf-8'))
    enum = set(schema['$defs']['event']['properties']['kind']['enum'])
    table = (root / 'docs' / 'outputs.md').read_text(encoding='utf-8')
    documented = set(re.findall(r'^\| `([a-z_]+)` \| (?:alarm|warning|info) \|', table, re.M))
    assert len(raised) >= 20  # the scan finds the detectors
    assert raised == enum == documented
