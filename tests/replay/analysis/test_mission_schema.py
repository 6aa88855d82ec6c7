"""Every key of every table gets one bad value of each kind; each error names file, table and
key, and no bad value is accepted. Keys are taken from the schema, so a key added there is
fed bad values here without a line more."""

import math
from pathlib import Path

import pytest

from ingest.errors import MissionConfigError
from ingest.mission import load_mission
from replay.analysis.mission_schema import TABLES, check_mission
from replay.cli import main

GOOD = {
    'number': 1.0, 'integer': 2, 'bool': True, 'string': 'x', 'stream': 'gyro',
    'field': 'angular_velocity', 'utc': '2026-01-01T00:00:00Z', 'vector3': [1.0, 0.0, 0.0],
    'unit_vector3': [0.0, 0.0, 1.0], 'quaternion': [0.0, 0.0, 0.0, 1.0],
    'positive_vector3': [1.0, 2.0, 3.0], 'vector3_pair': [[1.0, 0, 0], [0, 1.0, 0]],
    'lines2': ['1 a', '2 b'], 'names3': ['a', 'b', 'c'], 'codes': {'SAFE': 0, 'NADIR': 1},
    'file': 'm.toml',  # the mission file itself: a regular file beside it
}  # fmt: skip
BAD_NUMBERS = {
    'string': '"1.0"', 'bool': 'true', 'nan': 'nan', '+inf': 'inf', '-inf': '-inf',
    'huge': '1e308', 'huge int': '9223372036854775807',
}  # fmt: skip


def _literal(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return '[' + ', '.join(_literal(x) for x in v) + ']'
    if isinstance(v, dict):
        return '{ ' + ', '.join(f'{k} = {_literal(x)}' for k, x in v.items()) + ' }'
    return repr(v)


def _good_value(key):
    if key.kind == 'choice':
        return key.choices[0]
    if key.kind in ('number', 'integer') and key.low is not None:
        high = key.high if key.high is not None else key.low + 2
        return (key.low + high) / 2 if key.kind == 'number' else math.ceil(key.low + 0.5)
    return GOOD[key.kind]


def _document(table: str, key: str, literal: str) -> str:
    """A mission with one stream, and ``key = literal`` in ``table`` (its ``*`` is ``gyro``)."""
    stream = {'topic': '"/imu"', 'field': '"angular_velocity"'}
    concrete = table.replace('*', 'gyro')
    if concrete == 'streams.gyro':
        stream[key] = literal
        return '[streams.gyro]\n' + ''.join(f'{k} = {v}\n' for k, v in stream.items())
    head = '[streams.gyro]\n' + ''.join(f'{k} = {v}\n' for k, v in stream.items())
    return f'{head}[{concrete}]\n{key} = {literal}\n'


def _bad_literals(key) -> dict[str, str]:
    if key.kind in ('number', 'integer'):
        out = dict(BAD_NUMBERS)
        if key.low is not None:
            out['below'] = repr(key.low - 1.0 if key.kind == 'number' else int(key.low) - 1)
            if key.low_open:
                out['at the open bound'] = repr(
                    float(key.low) if key.kind == 'number' else int(key.low)
                )
        if key.high is not None and key.high < 1e9:
            out['above'] = repr(key.high + 1.0 if key.kind == 'number' else int(key.high) + 1)
        if key.kind == 'integer':
            out['float'] = '2.5'
        return out
    if key.kind == 'bool':
        return {'string': '"yes"', 'number': '1'}
    if key.kind in ('quaternion', 'unit_vector3'):
        return {
            'not unit': '[1.0, 1.0, 1.0' + (', 1.0]' if key.kind == 'quaternion' else ']'),
            'short': '[1.0]',
            'nan': '[nan, 0.0, 0.0, 1.0]',
            'strings': '["a", "b", "c"]',
        }
    if key.kind == 'codes':
        return {
            'number': '12.5', 'list': '[1, 2]', 'text codes': '{ a = "x" }', 'empty': '{}',
            'repeated code': '{ a = 1, b = 1 }', 'bool code': '{ a = true }',
        }  # fmt: skip
    if key.kind == 'file':
        return {'number': '12.5', 'device': '"/dev/zero"', 'absent': '"nowhere.txt"', 'empty': '""'}
    return {'number': '12.5', 'empty list': '[]', 'table-like': '{ a = 1 }'}


CASES = [
    pytest.param(t.name, k, label, literal, id=f'{t.name}:{k.name}:{label}')
    for t in TABLES
    for k in t.keys
    for label, literal in _bad_literals(k).items()
]


@pytest.mark.parametrize(('table', 'key', 'label', 'literal'), CASES)
def test_one_bad_value_per_key_is_refused_by_name(tmp_path, table, key, label, literal):
    path = tmp_path / 'm.toml'
    path.write_text(_document(table, key.name, literal))
    with pytest.raises(MissionConfigError) as err:
        check_mission(load_mission(path))
    text = str(err.value)
    concrete = table.replace('*', 'gyro')
    assert text.startswith('m.toml: ') and f'[{concrete}]' in text, text
    assert key.name in text, text


def _good_table(table, last: str) -> str:
    """``table`` with its required keys and ``last`` at good values, as TOML lines."""
    keys = [k for k in table.keys if k.required or k.name == last]
    if table.name == 'streams.*':
        keys = [k for k in keys if k.name not in ('topic', 'field')]
    return ''.join(f'{k.name} = {_literal(_good_value(k))}\n' for k in keys)


@pytest.mark.parametrize('table', [t for t in TABLES if t.keys], ids=lambda t: t.name)
def test_good_values_pass_and_a_misspelled_key_is_named_with_its_neighbour(tmp_path, table):
    path = tmp_path / 'm.toml'
    key = table.keys[-1]
    body = _good_table(table, key.name)
    head = '[streams.gyro]\ntopic = "/imu"\nfield = "angular_velocity"\n'
    concrete = table.name.replace('*', 'gyro')
    if concrete.startswith('filter.sensors'):
        head += '[filter]\ngyro = "gyro"\n'  # the table the sensors sit in needs its gyro
    path.write_text(head + body if concrete == 'streams.gyro' else f'{head}[{concrete}]\n{body}')
    check_mission(load_mission(path))
    typo = key.name[:-1] + ('x' if key.name[-1] != 'x' else 'y')
    path.write_text(_document(table.name, typo, _literal(_good_value(key))))
    with pytest.raises(MissionConfigError, match=rf"did you mean '{key.name}'"):
        check_mission(load_mission(path))


@pytest.mark.parametrize(
    ('typo', 'right'), [('comparre', 'compare'), ('predictions', 'prediction'), ('event', 'events')]
)
def test_a_misspelled_table_is_named_with_its_neighbour(tmp_path, typo, right):
    path = tmp_path / 'm.toml'
    path.write_text(f'[{typo}]\na = 1\n')
    with pytest.raises(MissionConfigError, match=rf"\[{typo}\].*did you mean '{right}'"):
        check_mission(load_mission(path))


def test_the_command_line_says_it_in_one_line_before_any_work(tmp_path, capsys):
    path = tmp_path / 'm.toml'
    path.write_text(
        '[streams.gyro]\ntopic = "/imu"\nfield = "w"\n[filter]\ngyro = "gyro"\ngyro_noise = nan\n'
    )
    log = tmp_path / 'absent.mcap'  # never opened: the mission is refused first
    assert main(['replay', str(log), '--config', str(path), '-o', str(tmp_path / 'o')]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and '[filter] gyro_noise' in err and 'nan' in err
    assert not Path(tmp_path / 'o').exists()


def _filter_mission(tmp_path, sensor: str) -> Path:
    path = tmp_path / 'm.toml'
    path.write_text(
        '[streams.gyro]\ntopic = "/imu"\nfield = "w"\n[streams.st]\ntopic = "/st"\nfield = "q"\n'
        f'[filter]\ngyro = "gyro"\n[filter.sensors.st]\n{sensor}'
    )
    return path


@pytest.mark.parametrize(
    ('sensor', 'key'),
    [
        ('kind = "quaternion"\nsigma = 1e-4\ndirection = [0.0, 0.0, 1.0]\n', 'direction'),
        ('kind = "quaternion"\nsigma = 1e-4\ntarget = "sun"\n', 'target'),
        (
            'kind = "vector"\ntarget = "sun"\nsigma = 1e-3\ndirection = [0.0, 0.0, 1.0]\n',
            'direction',
        ),
        (
            'kind = "vector"\ntarget = "sun"\nsigma = 1e-3\nsensitive_axes = [[1.0, 0, 0], [0, 1.0, 0]]\n',
            'sensitive_axes',
        ),
    ],
)
def test_a_key_the_sensor_kind_does_not_use_is_refused(tmp_path, sensor, key):
    """The issue's case: ``direction = [0, 0, 1]`` on a quaternion sensor was accepted silently."""
    from replay.analysis.mission_tables import sensor_specs

    mission = load_mission(_filter_mission(tmp_path, sensor))
    check_mission(mission)  # each key is well formed on its own
    with pytest.raises(MissionConfigError, match=rf'\[filter.sensors.st\] {key}'):
        sensor_specs(mission)


@pytest.mark.parametrize(
    'line',
    ['sigma = 1e308', 'reinit_after_s = 1e308', 'reinit_after_s = 99999999999999999999999999999',
     'direction = "gcrf_from_body"'],
)  # fmt: skip
def test_the_issues_overflows_are_range_errors_on_one_line(tmp_path, capsys, line):
    key = line.split(' = ')[0]
    table = '[filter]\ngyro = "gyro"\n' + (line + '\n' if key == 'reinit_after_s' else '')
    sensor = (
        ''
        if key == 'reinit_after_s'
        else f'[filter.sensors.gyro]\nkind = "vector"\ntarget = "sun"\nsigma = 0.1\n{line}\n'.replace(
            'sigma = 0.1\nsigma', 'sigma'
        )
    )
    path = tmp_path / 'm.toml'
    path.write_text('[streams.gyro]\ntopic = "/imu"\nfield = "w"\n' + table + sensor)
    assert (
        main(['replay', str(tmp_path / 'x.mcap'), '--config', str(path), '-o', str(tmp_path / 'o')])
        == 1
    )
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and f'] {key}: expected' in err, err
