"""Every table and key a mission file may hold, with type, unit, range and default: checked.

``check_mission`` walks the whole TOML document before any work: an unknown table or key is
an error with a did-you-mean; every value is checked for type (a TOML bool is not a number,
a string is not a number), finiteness and range, and a key naming a stream must name a
``[streams.*]`` table. Each error is a ``MissionConfigError`` naming the file, the table,
the key, what was expected and what was found. ``docs/mission-file.md`` documents these
tables (a test keeps the two equal) and ``marmotte draft-mission`` writes each key's
``doc`` above it.

``[sensors.*]`` (the MARMOTTES catalogue) is checked by ``sensors.catalogue``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ingest.errors import MissionConfigError
from ingest.input_files import InputFileError, check_input_file
from ingest.mission import Mission, suggest
from replay.analysis.mission_keys import LARGEST, TABLES, Key, Table, table_schema


def _children(name: str) -> list[str]:
    """The sub-table names of ``name`` (``*`` for any)."""
    prefix = f'{name}.' if name else ''
    return [
        t.name[len(prefix) :]
        for t in TABLES
        if t.name.startswith(prefix) and '.' not in t.name[len(prefix) :]
    ]


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _vector(value: Any, n: int) -> np.ndarray | None:
    if not (isinstance(value, list) and len(value) == n and all(map(_is_number, value))):
        return None
    v = np.asarray(value, dtype=np.float64)
    return v if np.all(np.isfinite(v)) and np.all(np.abs(v) <= LARGEST) else None


def _number_problem(key: Key, value: Any) -> str | None:
    """What is wrong with a number (its expectation), or None."""
    what = 'an integer' if key.kind == 'integer' else 'a number'
    rng = key.range_text() or f'|x| ≤ {LARGEST:g}'
    expected = f'{what} in {rng}' + (f' ({key.unit})' if key.unit != '-' else '')
    if key.kind == 'integer' and not (isinstance(value, int) and not isinstance(value, bool)):
        return expected
    if not _is_number(value) or not math.isfinite(value) or abs(value) > LARGEST:
        return expected
    lo, hi = key.low, key.high
    if lo is not None and (value < lo or (key.low_open and value == lo)):
        return expected
    if hi is not None and (value > hi or (key.high_open and value == hi)):
        return expected
    return None


def _file_problem(key: Key, value: Any, base: Path) -> str | None:
    """A file key's problem: not a string, absent, a device or a pipe, too large."""
    if not (isinstance(value, str) and value.strip()):
        return f'a {key.what} file name'
    try:
        check_input_file(base / value, key.what)
    except (InputFileError, FileNotFoundError) as err:
        return f'a {key.what} file ({err})'
    return None


def _problem(key: Key, value: Any, streams: list[str], base: Path) -> str | None:
    """What the value should have been, or None when it is right."""
    kind = key.kind
    if kind == 'file':
        return _file_problem(key, value, base)
    if kind in ('number', 'integer'):
        return _number_problem(key, value)
    if kind == 'bool':
        return None if isinstance(value, bool) else 'true or false'
    if kind == 'string':
        return None if isinstance(value, str) and value.strip() else 'a non-empty string'
    if kind == 'choice':
        return (
            None if value in key.choices else 'one of ' + ', '.join(f'"{c}"' for c in key.choices)
        )
    if kind == 'stream':
        ok = isinstance(value, str) and value in streams
        return None if ok else f'a stream among {sorted(streams)}'
    if kind in ('field', 'topics'):
        ok = (isinstance(value, str) and value) or (
            isinstance(value, list) and value and all(isinstance(f, str) and f for f in value)
        )
        return None if ok else f'a {"field path" if kind == "field" else "topic"} or a list of them'
    if kind == 'utc':
        from sensors.timescales import utc_ns_from_iso

        try:
            utc_ns_from_iso(value) if isinstance(value, str) else int('x')
        except ValueError:
            return 'an ISO-8601 UTC epoch such as "2026-06-21T06:00:00Z"'
        return None
    if kind == 'codes':
        ints = isinstance(value, dict) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value.values()
        )
        ok = ints and value and len(set(value.values())) == len(value)
        return None if ok else 'a table of names to distinct integers, { SAFE = 0, NADIR = 1 }'
    if kind in ('lines2', 'names3'):
        n = 2 if kind == 'lines2' else 3
        ok = isinstance(value, list) and len(value) == n and all(isinstance(x, str) for x in value)
        return None if ok else f'{n} strings'
    return _vector_problem(kind, value)


def _vector_problem(kind: str, value: Any) -> str | None:
    if kind == 'vector3_pair':
        ok = isinstance(value, list) and len(value) == 2
        ok = ok and all(_vector(v, 3) is not None and np.linalg.norm(v) > 0 for v in value)
        return None if ok else 'two non-zero vectors [[x, y, z], [x, y, z]]'
    n = 4 if kind == 'quaternion' else 3
    v = _vector(value, n)
    if kind == 'quaternion':
        unit = v is not None and abs(np.linalg.norm(v) - 1.0) <= 1e-6
        return None if unit else 'a unit quaternion [x, y, z, w] (norm 1 within 1e-6)'
    if kind == 'unit_vector3':
        unit = v is not None and abs(np.linalg.norm(v) - 1.0) <= 1e-6
        return None if unit else 'a unit vector [x, y, z] (norm 1 within 1e-6)'
    if kind == 'positive_vector3':
        return None if v is not None and np.all(v > 0) else 'three positive numbers'
    return None if v is not None else 'three finite numbers [x, y, z]'


def _check_table(mission: Mission, name: str, table: dict, streams: list[str]) -> None:
    schema = table_schema(name)
    if schema.checked_by:
        return
    where = f'[{name}]'
    subtables = _children(schema.name)
    for key, value in table.items():
        spec = schema.key(key)
        if spec is None and (key in subtables or '*' in subtables):
            if not isinstance(value, dict):
                raise MissionConfigError(mission.path, f'[{name}.{key}]', 'a table', repr(value))
            _check_table(mission, f'{name}.{key}', value, streams)
            continue
        if spec is None:
            options = [k.name for k in schema.keys] + [s for s in subtables if s != '*']
            raise MissionConfigError(
                mission.path, f'{where} {key}',
                f'a key of {where}: {", ".join(options) or "none"}', repr(key) + suggest(key, options),
            )  # fmt: skip
        expected = _problem(spec, value, streams, mission.path.parent)
        if expected is not None:
            raise MissionConfigError(mission.path, f'{where} {key}', expected, repr(value))
    for spec in schema.keys:
        if spec.required and spec.name not in table:
            raise MissionConfigError(
                mission.path,
                f'{where} {spec.name}',
                f'a value ({spec.doc[0].lower()}{spec.doc[1:]})',
                'none',
            )


def check_mission(mission: Mission) -> None:
    """Check every table and key of the mission file (the module says how).

    Raises:
        MissionConfigError: The first mistake, naming file, table, key, expected and found.
    """
    roots = _children('')
    streams = sorted((mission.raw.get('streams') or {}).keys())
    for name, table in mission.raw.items():
        if name not in roots:
            raise MissionConfigError(
                mission.path, f'[{name}]', f'a table among {", ".join(roots)}',
                repr(name) + suggest(name, roots),
            )  # fmt: skip
        if not isinstance(table, dict):
            raise MissionConfigError(mission.path, f'[{name}]', 'a table', repr(table))
        _check_table(mission, name, table, streams)
    if 'sensors' in mission.raw:
        from sensors.catalogue import load_sensors

        load_sensors(mission.path)


def reference_markdown() -> str:
    """The reference section of ``docs/mission-file.md``: one table of keys per table."""
    out = []
    for t in TABLES:
        out.append(f'### `[{t.name}]`\n')
        more = (
            ' Its keys are those of `docs/sensor-definitions.md`, checked by `sensors.catalogue`.'
        )
        out.append(t.doc + (more if t.checked_by else '') + '\n')
        if not t.keys:
            continue
        out.append('| key | type | unit | default | range / values | meaning |')
        out.append('|---|---|---|---|---|---|')
        for k in t.keys:
            values = ', '.join(f'`{c}`' for c in k.choices)
            rng = k.range_text() if k.kind in ('number', 'integer') else values
            out.append(f'| `{k.name}` | {k.kind} | {k.unit} | {k.default} | {rng} | {k.doc} |')
        out.append('')
    return '\n'.join(out) + '\n'


__all__ = [
    'LARGEST',
    'TABLES',
    'Key',
    'Table',
    'check_mission',
    'reference_markdown',
    'table_schema',
]
