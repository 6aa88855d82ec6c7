"""Random mission files through ``marmotte replay``: random tables (known, misspelled, made
up), keys from the schema and made up, values of every TOML type including NaN, ±inf, huge
numbers, empty strings and nested tables. The only outcomes are an exit code among 0–4 and,
on failure, one line on stderr naming the mission file or the log; never a traceback."""

import contextlib
import io
import json
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from replay.analysis.mission_schema import TABLES
from replay.cli import main

TABLE_NAMES = [
    *(t.name.replace('*', 'gyro') for t in TABLES),
    'comparre',
    'predictions',
    'event',
    'x',
]
KEYS = [*sorted({k.name for t in TABLES for k in t.keys}), 'sigmaa', 'foo', '']

scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(['gyro', 'sun', 'quaternion', 'vector', 'lvlh', 'itrf', '/dev/zero', 'm.toml']),
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=5),
    st.lists(st.lists(st.floats(-2, 2), max_size=4), max_size=3),
)


def _literal(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        return (
            'nan'
            if v != v
            else ('inf' if v == float('inf') else '-inf' if v == float('-inf') else repr(v))
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    return '[' + ', '.join(_literal(x) for x in v) + ']'


documents = st.dictionaries(
    st.sampled_from(TABLE_NAMES),
    st.dictionaries(st.sampled_from(KEYS), values, max_size=6),
    max_size=6,
)

BASE = '[streams.gyro]\ntopic = "/imu/data"\nfield = "angular_velocity"\n'


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents, with_base=st.booleans())
def test_random_mission_files_end_in_an_exit_code_and_one_line(doc, with_base):
    from tests.builders import write_imu_mcap

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        log = write_imu_mcap(tmp / 'imu.mcap', 100)
        lines = [BASE] if with_base else []
        for table, keys in doc.items():
            body = ''.join(f'{k} = {_literal(v)}\n' for k, v in keys.items() if k)
            lines.append(f'[{table}]\n{body}')
        mission = tmp / 'm.toml'
        mission.write_text('\n'.join(lines))
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(
                ['replay', str(log), '--config', str(mission), '-o', str(tmp / 'out'), '--quiet']
            )
        text = err.getvalue()
        assert code in (0, 1, 2, 3, 4), (code, text)
        assert 'Traceback' not in text
        if code:
            assert text.count('\n') == 1 and ('m.toml' in text or 'imu.mcap' in text), text


def _drafted(tmp: Path) -> tuple[Path, str]:
    from tests.independent_pass import IndependentPass, write_independent_pass

    log = tmp / 'pass.mcap'
    write_independent_pass(log, IndependentPass(duration_s=300.0, bias_step_s=150.0))
    mission = tmp / 'drafted.toml'
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(['draft-mission', str(log), '-o', str(mission), '--quiet']) == 0
    return log, mission.read_text()


_DRAFT: dict = {}


def _typed(spec):
    """Values a key's checks accept or nearly accept: its range's edges and inside it."""
    if spec.kind in ('number', 'integer'):
        lo = spec.low if spec.low is not None else -1e12
        hi = min(spec.high if spec.high is not None else 1e12, 1e12)
        if spec.kind == 'integer':
            return st.integers(int(lo), int(hi))
        return st.one_of(st.floats(lo, hi), st.sampled_from([lo, hi, (lo + hi) / 2]))
    if spec.kind == 'choice':
        return st.sampled_from(spec.choices)
    if spec.kind == 'bool':
        return st.booleans()
    if spec.kind in ('unit_vector3', 'quaternion'):
        n = 3 if spec.kind == 'unit_vector3' else 4
        return (
            st.lists(st.floats(-1, 1), min_size=n, max_size=n)
            .filter(lambda v: sum(x * x for x in v) > 0.01)
            .map(lambda v: [x / sum(y * y for y in v) ** 0.5 for x in v])
        )
    if spec.kind == 'stream':
        return st.sampled_from(
            ['gyro', 'star_tracker', 'onboard', 'sun_sensor', 'magnetometer', 'gnss']
        )
    return values


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    table=st.sampled_from([t for t in TABLES if t.keys and not t.name.startswith('sensors')]),
    data=st.data(),
    value=values,
)
def test_one_key_of_a_working_mission_set_at_random(table, data, value):
    """A drafted mission that replays, with one key of one table given a random value: the
    replay runs or refuses in one line, never a traceback (values that pass the checks reach
    the filter, the prediction and the outputs)."""
    import tomllib

    if not _DRAFT:
        _DRAFT['dir'] = Path(tempfile.mkdtemp(prefix='marmotte-fuzz-'))
        _DRAFT['log'], _DRAFT['text'] = _drafted(_DRAFT['dir'])
    spec = data.draw(st.sampled_from(table.keys))
    key = spec.name
    if data.draw(st.booleans()):  # half the time a value of the key's own type and range
        value = data.draw(_typed(spec))
    name = table.name.replace(
        '*', 'star_tracker' if table.name.startswith('filter.sensors') else 'gyro'
    )
    doc = tomllib.loads(_DRAFT['text'])
    where = doc
    for part in name.split('.'):
        where = where.setdefault(part, {})
    where[key] = value
    lines = []

    def emit(prefix, body):
        scalars = {k: v for k, v in body.items() if not isinstance(v, dict)}
        lines.append(
            f'[{prefix}]\n' + ''.join(f'{k} = {_literal(v)}\n' for k, v in scalars.items())
        )
        for k, v in body.items():
            if isinstance(v, dict):
                emit(f'{prefix}.{k}', v)

    for top, body in doc.items():
        emit(top, body)
    tmp = Path(tempfile.mkdtemp(dir=_DRAFT['dir']))
    mission = tmp / 'm.toml'
    mission.write_text('\n'.join(lines))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(
            [
                'replay',
                str(_DRAFT['log']),
                '--config',
                str(mission),
                '-o',
                str(tmp / 'out'),
                '--quiet',
            ]
        )
    text = err.getvalue()
    assert code in (0, 1, 2, 3, 4), (code, text)
    assert 'Traceback' not in text and 'please report it' not in text, text
    if code:
        assert text.count('\n') == 1 and ('m.toml' in text or 'pass.mcap' in text), text
