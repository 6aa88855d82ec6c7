"""Packet layouts: what the octets after each APID's primary header hold, and how to calibrate them.

A layout file (TOML) declares the secondary header's time code once and each APID's fields::

    [time]                     # the time code every packet carries (ingest.time_codes)
    code = "cuc"               # cuc | cds
    coarse_octets = 4
    fine_octets = 2
    epoch = "1958-01-01T00:00:00"
    scale = "TAI"              # TAI | GPS | UTC
    offset = 0                 # octets after the primary header

    [apid.100]
    name = "imu"               # the stream's topic (default "apid_100")
    csv = "imu.csv"            # ccsdspy's layout CSV, relative to this file; or:
    fields = [
      ["SHCOARSE", "uint", 32],
      ["SHFINE", "uint", 16],
      ["GYRO", "int(3)", 16],  # an array, as ccsdspy's CSV writes it: type(shape)
    ]

    [apid.100.calibration.GYRO]
    polynomial = [0.0, 1.0e-5] # engineering = c0 + c1 raw + c2 raw² + ...
    unit = "rad/s"

    [apid.100.calibration.TEMP]
    table = [[0, 233.15], [4095, 358.15]]  # raw → engineering, linear between points
    unit = "K"

Fields follow the primary header, as in ccsdspy (``name,data_type,bit_length`` with an
optional ``bit_offset`` column). A layout whose fields have a fixed total length fixes the
packet's length (``fixed_length``), which framing checks; an ``expand`` array makes it
variable-length. A CSV given alone (``--layout imu.csv``) is the layout of every APID of the
file, with the default time code. Every error names the file, the line or key, what was
expected and what was found.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ingest.ccsds_framing import APID_COUNT, PRIMARY_HEADER_OCTETS
from ingest.errors import MissionConfigError
from ingest.input_files import check_input_file
from ingest.time_codes import TimeCode

DATA_TYPES = ('uint', 'int', 'float', 'str', 'fill')
_TIME_KEYS = set(TimeCode.__dataclass_fields__)
_APID_KEYS = {'name', 'csv', 'fields', 'calibration'}


@dataclass(frozen=True)
class FieldSpec:
    """One field of a packet's data field.

    Attributes:
        name: The column it becomes.
        data_type: ``uint``, ``int``, ``float``, ``str`` or ``fill``.
        bit_length: Bits of one element.
        shape: Elements of an array (``None`` for a scalar, ``'expand'`` for the rest of a
            variable-length packet).
        bit_offset: Bit offset from the end of the primary header (``None``: after the
            previous field).
    """

    name: str
    data_type: str
    bit_length: int
    shape: int | str | None = None
    bit_offset: int | None = None


@dataclass(frozen=True)
class Calibration:
    """Raw → engineering: a polynomial (ascending powers) or a table (linear between points).

    Attributes:
        polynomial: c0, c1, … (engineering = Σ cₖ rawᵏ), or empty.
        table: (raw, engineering) points, raw increasing, or empty.
        unit: The engineering unit.
    """

    polynomial: tuple[float, ...] = ()
    table: tuple[tuple[float, float], ...] = ()
    unit: str | None = None


@dataclass(frozen=True)
class ApidLayout:
    """The layout of one APID's packets."""

    apid: int
    name: str
    fields: tuple[FieldSpec, ...]
    calibration: dict[str, Calibration] = field(default_factory=dict)

    @property
    def fixed_length(self) -> int | None:
        """Total packet length, octets, primary header included; ``None`` if variable."""
        end = 0
        at = 0
        for f in self.fields:
            if isinstance(f.shape, str):
                return None
            start = at if f.bit_offset is None else f.bit_offset
            at = start + f.bit_length * (f.shape or 1)
            end = max(end, at)
        return PRIMARY_HEADER_OCTETS + math.ceil(end / 8)

    def to_json(self, time: TimeCode) -> bytes:
        """The layout and the time code as JSON (a channel's schema)."""
        return json.dumps({'layout': asdict(self), 'time': asdict(time)}).encode()

    @staticmethod
    def from_json(data: bytes) -> tuple[ApidLayout, TimeCode]:
        """Inverse of ``to_json``."""
        obj = json.loads(data)
        lay = obj['layout']
        fields = tuple(FieldSpec(**f) for f in lay['fields'])
        cal = {
            k: Calibration(tuple(v['polynomial']), tuple(tuple(p) for p in v['table']), v['unit'])
            for k, v in lay['calibration'].items()
        }
        return ApidLayout(lay['apid'], lay['name'], fields, cal), TimeCode(**obj['time'])


@dataclass(frozen=True)
class PacketLayouts:
    """Every declared APID's layout, the shared time code, and the file they came from.

    ``default`` (a CSV given alone) lays out any APID that has no layout of its own.
    """

    source: Path
    time: TimeCode = field(default_factory=TimeCode)
    apids: dict[int, ApidLayout] = field(default_factory=dict)
    default: tuple[FieldSpec, ...] | None = None

    def for_apid(self, apid: int) -> ApidLayout | None:
        """The layout of ``apid`` (the default one if it has none), or ``None``."""
        if apid in self.apids:
            return self.apids[apid]
        if self.default is not None:
            return ApidLayout(apid, f'apid_{apid}', self.default)
        return None


def _split_type(path: Path, where: str, text: str) -> tuple[str, int | str | None]:
    """``uint`` → (uint, None); ``int(3)`` → (int, 3); ``uint(expand)`` → (uint, 'expand')."""
    text = text.strip()
    base, _, rest = text.partition('(')
    base = base.strip()
    if base not in DATA_TYPES:
        raise MissionConfigError(
            path, where, f'a data type among {", ".join(DATA_TYPES)}', repr(text)
        )
    if not rest:
        return base, None
    inner = rest.rstrip(')').strip()
    if inner == 'expand':
        if base != 'uint':  # ccsdspy's expanding arrays are unsigned
            raise MissionConfigError(path, where, 'an expanding array of uint', repr(text))
        return base, 'expand'
    if inner.isdigit() and int(inner) > 0:
        return base, int(inner)
    raise MissionConfigError(path, where, 'an array shape: a positive count or expand', repr(text))


def _field(
    path: Path, where: str, name: object, dtype: object, bits: object, offset: object = None
) -> FieldSpec:
    if not isinstance(name, str) or not name.strip():
        raise MissionConfigError(path, where, 'a field name', repr(name))
    if not isinstance(dtype, str):
        raise MissionConfigError(path, where, 'a data type string', repr(dtype))
    base, shape = _split_type(path, where, dtype)
    try:
        bit_length = int(str(bits).strip())
    except ValueError:
        raise MissionConfigError(path, where, 'a bit length (an integer)', repr(bits)) from None
    limit = 64 if base != 'str' else 1 << 16
    if not 1 <= bit_length <= limit or (base == 'float' and bit_length not in (32, 64)):
        raise MissionConfigError(path, where, f'a bit length for {base}', str(bit_length))
    bit_offset = None
    if offset not in (None, ''):
        try:
            bit_offset = int(str(offset).strip())
        except ValueError:
            raise MissionConfigError(
                path, where, 'a bit offset (an integer)', repr(offset)
            ) from None
    return FieldSpec(name.strip(), base, bit_length, shape, bit_offset)


def read_layout_csv(path: Path) -> tuple[FieldSpec, ...]:
    """Fields from ccsdspy's CSV layout (``name, data_type, bit_length[, bit_offset]``).

    Raises:
        MissionConfigError: Naming the line that is wrong.
    """
    check_input_file(path, 'packet layout')
    with path.open(newline='', encoding='utf-8') as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    if not rows:
        raise MissionConfigError(
            path, 'line 1', 'a header name,data_type,bit_length', 'an empty file'
        )
    header = [h.strip() for h in rows[0]]
    need = ['name', 'data_type', 'bit_length']
    if header[:3] != need or header[3:] not in ([], ['bit_offset']):
        raise MissionConfigError(
            path, 'line 1', 'name,data_type,bit_length[,bit_offset]', ','.join(header)
        )
    out = []
    for i, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise MissionConfigError(path, f'line {i}', f'{len(header)} columns', f'{len(row)}')
        out.append(_field(path, f'line {i}', *row))
    return _checked_fields(path, tuple(out))


def _checked_fields(path: Path, fields: tuple[FieldSpec, ...]) -> tuple[FieldSpec, ...]:
    names = [f.name for f in fields]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MissionConfigError(path, 'fields', 'distinct field names', f'{", ".join(dup)} twice')
    expanding = [i for i, f in enumerate(fields) if f.shape == 'expand']
    if expanding and expanding != [len(fields) - 1]:
        raise MissionConfigError(
            path, 'fields', 'an expand array only as the last field', names[expanding[0]]
        )
    return fields


def _calibration(path: Path, key: str, table: object) -> Calibration:
    if not isinstance(table, dict) or not ({'polynomial', 'table'} & set(table)):
        raise MissionConfigError(
            path, key, 'a table with polynomial or table, and unit', repr(table)
        )
    unknown = set(table) - {'polynomial', 'table', 'unit'}
    if unknown:
        raise MissionConfigError(
            path, key, 'polynomial, table and unit', ', '.join(sorted(unknown))
        )
    poly = table.get('polynomial', [])
    points = table.get('table', [])
    if not isinstance(poly, list) or not all(isinstance(c, int | float) for c in poly):
        raise MissionConfigError(path, f'{key}.polynomial', 'a list of numbers', repr(poly))
    ok_points = isinstance(points, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(v, int | float) for v in p)
        for p in points
    )
    if not ok_points or (points and any(b[0] <= a[0] for a, b in itertools.pairwise(points))):
        raise MissionConfigError(
            path, f'{key}.table', '[raw, engineering] pairs, raw increasing', repr(points)
        )
    if bool(poly) == bool(points):
        raise MissionConfigError(path, key, 'either polynomial or table', 'both or neither')
    unit = table.get('unit')
    if unit is not None and not isinstance(unit, str):
        raise MissionConfigError(path, f'{key}.unit', 'a unit name', repr(unit))
    return Calibration(
        tuple(float(c) for c in poly), tuple((float(a), float(b)) for a, b in points), unit
    )


def _apid_layout(path: Path, apid_text: str, table: object) -> ApidLayout:
    key = f'apid.{apid_text}'
    if not apid_text.isdigit() or not 0 <= int(apid_text) < APID_COUNT:
        raise MissionConfigError(path, key, 'an APID from 0 to 2047', repr(apid_text))
    if not isinstance(table, dict):
        raise MissionConfigError(path, key, 'a table', repr(table))
    unknown = set(table) - _APID_KEYS
    if unknown:
        raise MissionConfigError(
            path, key, ', '.join(sorted(_APID_KEYS)), ', '.join(sorted(unknown))
        )
    apid = int(apid_text)
    if ('csv' in table) == ('fields' in table):
        raise MissionConfigError(path, key, 'either csv or fields', 'both or neither')
    if 'csv' in table:
        fields = read_layout_csv(path.parent / str(table['csv']))
    else:
        rows = table['fields']
        if not isinstance(rows, list) or not rows:
            raise MissionConfigError(
                path, f'{key}.fields', 'a list of [name, type, bits]', repr(rows)
            )
        specs = []
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) not in (3, 4):
                raise MissionConfigError(
                    path, f'{key}.fields[{i}]', '[name, type, bits(, offset)]', repr(row)
                )
            specs.append(_field(path, f'{key}.fields[{i}]', *row))
        fields = _checked_fields(path, tuple(specs))
    name = table.get('name', f'apid_{apid}')
    if not isinstance(name, str) or not name:
        raise MissionConfigError(path, f'{key}.name', 'a stream name', repr(name))
    cal_table = table.get('calibration', {})
    if not isinstance(cal_table, dict):
        raise MissionConfigError(path, f'{key}.calibration', 'a table per field', repr(cal_table))
    names = {f.name for f in fields}
    cal = {}
    for fname, spec in cal_table.items():
        if fname not in names:
            raise MissionConfigError(
                path,
                f'{key}.calibration.{fname}',
                f'a field among {", ".join(sorted(names))}',
                repr(fname),
            )
        cal[fname] = _calibration(path, f'{key}.calibration.{fname}', spec)
    return ApidLayout(apid, name, fields, cal)


def time_code_from_table(path: Path, key: str, table: object) -> TimeCode:
    """A ``TimeCode`` from a TOML table (defaults for what it omits), checked."""
    if not isinstance(table, dict):
        raise MissionConfigError(path, key, 'a table', repr(table))
    unknown = set(table) - _TIME_KEYS
    if unknown:
        raise MissionConfigError(
            path, key, ', '.join(sorted(_TIME_KEYS)), ', '.join(sorted(unknown))
        )
    defaults = TimeCode()
    for k, v in table.items():
        want = type(getattr(defaults, k))
        if type(v) is not want:
            raise MissionConfigError(path, f'{key}.{k}', f'a {want.__name__}', repr(v))
    code = TimeCode(**table)
    bad = code.problems()
    if bad:
        k, expected, found = bad[0]
        raise MissionConfigError(path, f'{key}.{k}', expected, found)
    return code


def layouts_from_table(path: Path, doc: dict) -> PacketLayouts:
    """Layouts from a parsed TOML document (a layout file, or a mission file's ``[packets]``)."""
    unknown = set(doc) - {'time', 'apid'}
    if unknown:
        raise MissionConfigError(
            path, ', '.join(sorted(unknown)), 'time or apid tables', 'other keys'
        )
    time = time_code_from_table(path, 'time', doc.get('time', {}))
    apid_tables = doc.get('apid', {})
    if not isinstance(apid_tables, dict):
        raise MissionConfigError(path, 'apid', 'a table per APID', repr(apid_tables))
    apids = {int(k): _apid_layout(path, k, v) for k, v in apid_tables.items() if k.isdigit()}
    for k in apid_tables:
        if not k.isdigit():
            _apid_layout(path, k, apid_tables[k])  # raises, naming the key
    names = [a.name for a in apids.values()]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MissionConfigError(path, 'apid.*.name', 'a distinct name per APID', f'{dup[0]} twice')
    return PacketLayouts(path, time, apids)


__all__ = [
    'DATA_TYPES',
    'ApidLayout',
    'Calibration',
    'FieldSpec',
    'PacketLayouts',
    'layouts_from_table',
    'read_layout_csv',
    'time_code_from_table',
]
