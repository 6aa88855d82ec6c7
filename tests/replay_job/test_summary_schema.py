"""``summary.json`` against its documented JSON Schema (``docs/summary.schema.json``)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

jsonschema = pytest.importorskip('jsonschema')

SCHEMA = Path(__file__).resolve().parents[2] / 'docs' / 'summary.schema.json'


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
