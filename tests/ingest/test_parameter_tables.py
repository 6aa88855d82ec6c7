"""Parameter tables: long and wide form, CSV and Parquet, times exact; vectors from parameters.

The tables are written here with the csv module and pyarrow directly; expected epochs are
computed from the calendar and GPS − UTC = 18 s (IERS Bulletin C, from 2017-01-01).
"""

from __future__ import annotations

import csv

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.damage import Damage
from ingest.errors import FormatError, MissionConfigError
from ingest.inspection import inspect_log
from ingest.log_layout import read_layout
from ingest.mission import load_mission, read_mission_pass
from ingest.read import read_pass

NS = 1_000_000_000
T0 = 1_767_225_600 * NS  # 2026-01-01T00:00:00Z
GPS_T0_S = 16_797 * 86_400 + 18  # GPS seconds from 1980-01-06 of T0 (16,797 days, 18 leap s)


def _iso(t_ns: int) -> str:
    return str(np.datetime64(t_ns, 'ns')) + 'Z'


def _gps_text(t_ns: int) -> str:
    s, ns = divmod(t_ns - T0, NS)
    return f'{GPS_T0_S + s}.{ns:09d}'


def _long_rows(n: int = 30):
    rng = np.random.default_rng(4)
    rows = []
    for i in range(n):
        t = T0 + i * 100_000_000 + 123  # ns that a float of GPS seconds could not hold
        for axis, jitter in (('X', 0), ('Y', 1_000), ('Z', -2_000)):  # µs apart in the export
            rows.append(
                (t + jitter, f'GYRO_{axis}', int(rng.integers(0, 4096)), float(rng.normal()))
            )
    rows.append((T0 + 5 * NS, 'MODE', 3, 'SAFE'))
    return rows


def _write_csv(path, header, rows):
    with path.open('w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_iso_and_gps_seconds_give_the_same_epochs_to_the_ns(tmp_path):
    rows = _long_rows()
    iso = _write_csv(
        tmp_path / 'iso.csv',
        ['time', 'parameter', 'raw', 'engineering'],
        [(_iso(t), p, r, v) for t, p, r, v in rows],
    )
    gps = _write_csv(
        tmp_path / 'gps.csv',
        ['time', 'parameter', 'raw', 'engineering'],
        [(_gps_text(t), p, r, v) for t, p, r, v in rows],
    )
    (tmp_path / 'gps.toml').write_text(
        '[table]\ntime_format = "seconds"\nscale = "GPS"\nepoch = "1980-01-06T00:00:00"\n'
    )
    a = read_pass(iso)
    b = read_pass(gps, layouts=read_layout(tmp_path / 'gps.toml'))
    assert sorted(a.streams) == ['GYRO_X', 'GYRO_Y', 'GYRO_Z', 'MODE']
    for name in a.streams:
        expected = [t for t, p, _, _ in rows if p == name]
        assert a[name].t_ns.tolist() == expected
        assert b[name].t_ns.tolist() == expected
    x = [(r, v) for _, p, r, v in rows if p == 'GYRO_X']
    assert a['GYRO_X']['raw'].tolist() == [r for r, _ in x]
    assert a['GYRO_X']['value'].tolist() == [v for _, v in x]
    assert a['MODE']['value'].tolist() == ['SAFE']  # an enumeration stays text
    assert a.format == 'table'


def test_wide_parquet_with_empty_cells_gives_each_parameter_its_samples(tmp_path):
    t = pa.array([T0 + i * NS for i in range(6)], pa.timestamp('ns', tz='UTC'))
    mag = pa.array([1e-5, None, 2e-5, None, 3e-5, None])
    temp = pa.array([None, 290.0, None, None, None, 291.5])
    pq.write_table(
        pa.table({'utc': t, 'MAG_X': mag, 'TEMP': temp}), tmp_path / 'hk.parquet', row_group_size=4
    )
    (tmp_path / 'wide.toml').write_text('[table]\ntime = "utc"\n')
    p = read_pass(tmp_path / 'hk.parquet', layouts=read_layout(tmp_path / 'wide.toml'))
    assert p['MAG_X'].t_ns.tolist() == [T0, T0 + 2 * NS, T0 + 4 * NS]
    assert p['TEMP']['value'].tolist() == [290.0, 291.5]
    report = inspect_log(tmp_path / 'hk.parquet', read_layout(tmp_path / 'wide.toml')).as_dict()
    assert {c['topic']: c['count'] for c in report['channels']} == {'MAG_X': 3, 'TEMP': 2}


def _mission(tmp_path, extra: str) -> object:
    (tmp_path / 'm.toml').write_text(
        '[streams.gyro]\ntopic = ["GYRO_X", "GYRO_Y", "GYRO_Z"]\nfield = "value"\nunit = "deg/s"\n'
        + extra
    )
    return load_mission(tmp_path / 'm.toml')


def test_parameters_paired_within_a_tolerance_make_one_vector(tmp_path):
    rows = _long_rows()
    log = _write_csv(
        tmp_path / 'tm.csv',
        ['time', 'parameter', 'raw', 'engineering'],
        [(_iso(t), p, r, v) for t, p, r, v in rows],
    )
    p = read_mission_pass(log, _mission(tmp_path, 'pair_within_s = 0.00001\n'))
    gyro = p['gyro']
    assert gyro.t_ns.tolist() == [t for t, q, _, _ in rows if q == 'GYRO_X']
    deg = np.pi / 180
    for axis in 'XYZ':
        expected = [v * deg for _, q, _, v in rows if q == f'GYRO_{axis}']
        np.testing.assert_allclose(gyro[f'GYRO_{axis}.value'], expected, rtol=1e-15)
    # equal epochs only: the Y and Z samples are µs off, so nothing pairs, and that is said
    strict = read_mission_pass(log, _mission(tmp_path, ''))
    assert len(strict['gyro']) == 0
    assert any('30 epochs of GYRO_X' in str(w) for w in strict.warnings)


def test_interpolated_parameters_follow_a_line(tmp_path):
    t = np.arange(0, 10 * NS, NS // 10) + T0
    rows = [(_iso(int(x)), 'GYRO_X', 0, float(i)) for i, x in enumerate(t)]
    rows += [
        (_iso(int(x) + 50_000_000), f'GYRO_{a}', 0, float(i) + 0.5)
        for a in 'YZ'
        for i, x in enumerate(t)
    ]
    log = _write_csv(tmp_path / 'tm.csv', ['time', 'parameter', 'raw', 'engineering'], rows)
    p = read_mission_pass(log, _mission(tmp_path, 'interpolate = true\n'))
    g = p['gyro']
    assert len(g) == len(t) - 1  # the first X epoch is before any Y sample
    np.testing.assert_allclose(g['GYRO_Y.value'], g['GYRO_X.value'], atol=1e-12)


def test_an_unreadable_time_loses_its_row_only_and_names_it(tmp_path):
    rows = [(_iso(T0 + i * NS), 'V', i, float(i)) for i in range(5)]
    rows[2] = ('2026-13-45T00:00:00Z', 'V', 2, 2.0)
    log = _write_csv(tmp_path / 'tm.csv', ['time', 'parameter', 'raw', 'engineering'], rows)
    p = read_pass(log)
    assert p['V']['value'].tolist() == [0.0, 1.0, 3.0, 4.0]
    damage = [w for w in p.warnings if isinstance(w, Damage)]
    assert len(damage) == 1 and 'row 4' in str(damage[0]) and "'time'" in str(damage[0])


def test_a_table_without_its_time_column_is_refused_naming_the_columns(tmp_path):
    log = _write_csv(
        tmp_path / 'x.csv', ['when', 'parameter', 'engineering'], [('2026-01-01', 'A', 1)]
    )
    with pytest.raises(
        FormatError, match=r"x\.csv: expected a time column 'time', found columns when"
    ):
        read_pass(log)


@pytest.mark.parametrize(
    ('text', 'key'),
    [
        ('[table]\nform = "tall"\n', 'table.form'),
        ('[table]\nscale = "TT"\n', 'table.scale'),
        ('[table]\nepoch = "soon"\n', 'table.epoch'),
        ('[table]\ncolumn = "t"\n', 'table'),
    ],
)
def test_table_layout_errors_name_the_key(tmp_path, text, key):
    (tmp_path / 'bad.toml').write_text(text)
    with pytest.raises(MissionConfigError, match=rf'bad\.toml: {key}: expected'):
        read_layout(tmp_path / 'bad.toml')


def test_a_csv_of_seconds_is_read_as_seconds_without_a_layout(tmp_path):
    rows = [(f'{1_767_225_600 + i}.25', 'V', i, float(i)) for i in range(3)]
    log = _write_csv(tmp_path / 'tm.csv', ['time', 'parameter', 'raw', 'engineering'], rows)
    assert read_pass(log)['V'].t_ns.tolist() == [T0 + i * NS + NS // 4 for i in range(3)]


def test_the_unit_column_converts_to_si_when_the_mission_gives_none(tmp_path):
    rows = [(_iso(T0 + i * NS), f'GYRO_{a}', 0, 1.0, 'deg/s') for i in range(3) for a in 'XYZ']
    log = _write_csv(tmp_path / 'tm.csv', ['time', 'parameter', 'raw', 'engineering', 'unit'], rows)
    assert read_pass(log)['GYRO_X'].units == {'value': 'deg/s'}
    (tmp_path / 'm.toml').write_text(
        '[streams.gyro]\ntopic = ["GYRO_X", "GYRO_Y", "GYRO_Z"]\nfield = "value"\n'
    )
    gyro = read_mission_pass(log, load_mission(tmp_path / 'm.toml'))['gyro']
    np.testing.assert_allclose(gyro['GYRO_Z.value'], np.pi / 180, rtol=1e-15)
    assert set(gyro.units.values()) == {'rad/s'}


def _seconds_reference(values):
    """Decimal seconds to ns one string at a time: the parser's reference."""
    digits = set('0123456789')
    out, ok = [], []
    for v in values:
        v = v.strip(' \t') if isinstance(v, str) else ''
        body = v.lstrip('+-')
        whole, _, frac = body.partition('.')
        good = (
            len(v) - len(body) <= 1
            and 1 <= len(whole) <= 18
            and set(whole) <= digits
            and set(frac) <= digits
            and len(frac) <= 9
        )
        good = good and int(whole) <= 9_223_372_035  # ns beyond would overflow an int64
        ns = int(whole) * 10**9 + int(frac.ljust(9, '0')) if good else 0
        out.append(-ns if good and v.startswith('-') else ns)
        ok.append(good)
    return out, ok


@settings(max_examples=200)
@given(
    st.lists(
        st.one_of(
            st.builds(
                lambda sign, w, f: f'{sign}{w}{"." + f if f is not None else ""}',
                st.sampled_from(['', '-', '+']),
                st.integers(0, 10**11),
                st.one_of(st.none(), st.text('0123456789', max_size=9)),
            ),
            st.text(st.sampled_from('0123456789.+- \tx'), max_size=12),
            st.none(),
        ),
        max_size=40,
    )
)
def test_decimal_seconds_parse_exactly_like_the_one_by_one_reference(values):
    from ingest.parameter_table import _parse_seconds_text

    ns, ok = _parse_seconds_text(pa.array(values, pa.string()))
    ref_ns, ref_ok = _seconds_reference(values)
    assert ok.tolist() == ref_ok
    assert [n if k else 0 for n, k in zip(ns.tolist(), ok.tolist(), strict=True)] == ref_ns
