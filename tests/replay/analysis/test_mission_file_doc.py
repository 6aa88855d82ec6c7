"""docs/mission-file.md documents every key the checker accepts, and no other; the checker
knows every key the replay's readers take."""

import re
from dataclasses import fields
from pathlib import Path

from ingest import mission as ingest_mission
from reconstruct.attitude_filter import FilterSettings
from replay.analysis import mission_tables, pass_events
from replay.analysis.mission_schema import TABLES, table_schema
from sensors import orbit_config

DOC = Path(__file__).parents[3] / 'docs' / 'mission-file.md'


def documented() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    table = None
    for line in DOC.read_text(encoding='utf-8').splitlines():
        head = re.match(r'^### `\[([a-z_.*]+)\]`', line)
        if head:
            table = head.group(1)
            out[table] = set()
        row = re.match(r'^\| `([a-z_0-9]+)` \|', line)
        if row and table is not None:
            out[table].add(row.group(1))
    return out


def test_every_accepted_key_is_documented_and_every_documented_key_accepted():
    doc = documented()
    schema = {t.name: {k.name for k in t.keys} for t in TABLES}
    assert doc == schema


def test_the_reference_section_is_the_one_the_schema_prints():
    from replay.analysis.mission_schema import reference_markdown

    text = DOC.read_text(encoding='utf-8')
    assert text[text.index('### `[mission]`') :] == reference_markdown(), (
        'regenerate: docs/mission-file.md from "### `[mission]`" on is reference_markdown()'
    )


def test_the_checker_knows_every_key_the_readers_take():
    keys = lambda name: {k.name for k in table_schema(name).keys}  # noqa: E731
    assert keys('streams.*') == ingest_mission._STREAM_KEYS
    assert keys('mission') == ingest_mission._MISSION_KEYS
    assert set(orbit_config._ELEMENTS) == keys('orbit.elements')
    assert set(pass_events.DEFAULTS) == keys('events')
    assert {f.name for f in fields(FilterSettings)} | {'gyro', 'gyro_sample'} == keys('filter')
    assert keys('filter.sensors.*') == mission_tables._SENSOR_KEYS
    assert keys('prediction') >= mission_tables._BOIS_KEYS
    plan = {f.name for f in fields(mission_tables.PlanSettings)} - {'plan'} | {'file'}
    assert plan == keys('plan')


def test_the_defaults_documented_are_the_readers_defaults():
    for key, value in pass_events.DEFAULTS.items():
        assert float(table_schema('events').key(key).default) == value, key
    for f in fields(FilterSettings):
        key = table_schema('filter').key(f.name)
        if isinstance(f.default, float):
            assert float(key.default) == f.default, f.name
