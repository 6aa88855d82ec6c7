"""Mission files (TOML): which topic and field become which measurement stream.

Example::

    [mission]
    name = "leo-demo"
    time_basis = "header"          # default for every stream: log | publish | header

    [streams.gyro]
    topic = "/imu/data"
    field = "angular_velocity"     # a member (all its leaves) or a leaf; or a list of them
    unit = "rad/s"
    frame = "imu_link"

    [streams.mag]
    topic = "/mag"
    field = ["magnetic_field.x", "magnetic_field.y", "magnetic_field.z"]
    unit = "uT"                    # converted to tesla on read
    time_basis = "log"

Values are converted to SI on read: the stream's ``units`` then name the SI unit. Known
non-SI units: ``deg``, ``deg/s``, ``uT``, ``nT``, ``mG``, ``G``, ``km``, ``km/s``, ``mm``,
``g`` (standard gravity, to m/s^2).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Collection
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ingest.damage import Notice
from ingest.errors import FieldError, MissionConfigError
from ingest.input_files import check_input_file
from ingest.log_layout import Layout, read_layout
from ingest.read import read_pass
from ingest.stream import Pass, Stream, TimeBasis
from ingest.stream_pairing import pair_streams

#: Non-SI unit → (SI unit, factor to multiply by).
UNIT_TO_SI: dict[str, tuple[str, float]] = {
    'deg': ('rad', math.pi / 180.0),
    'deg/s': ('rad/s', math.pi / 180.0),
    'uT': ('T', 1e-6),
    'nT': ('T', 1e-9),
    'mG': ('T', 1e-7),
    'G': ('T', 1e-4),
    'km': ('m', 1e3),
    'km/s': ('m/s', 1e3),
    'mm': ('m', 1e-3),
    'g': ('m/s^2', 9.80665),
}
SI_UNITS = {'rad', 'rad/s', 'T', 'm', 'm/s', 'm/s^2', 's', '1', 'K', 'N.m', 'W', 'A', 'V'}

_STREAM_KEYS = {
    'topic', 'field', 'unit', 'frame', 'time_basis', 'convention', 'scalar',
    'pair_within_s', 'interpolate',
}  # fmt: skip
CONVENTIONS = ('auto', 'body_from_gcrf', 'gcrf_from_body')
SCALAR_ORDERS = ('first', 'last')
_MISSION_KEYS = {'name', 'time_basis', 'description', 'object_name', 'object_id', 'body_frame'}


@dataclass(frozen=True)
class StreamSpec:
    """How one measurement stream is read.

    Attributes:
        name: The measurement's name (the TOML table name).
        topic: The topic it comes from.
        fields: Field paths or members.
        unit: The unit the values are recorded in (converted to SI on read).
        frame: The frame the values are expressed in (``None``: header.frame_id).
        time_basis: Which recorded time indexes the stream.
        convention: For an attitude stream: what its quaternion rotates, ``body_from_gcrf``,
            ``gcrf_from_body`` or ``auto`` (decided from the gyro by the replay).
        scalar: For an attitude stream of four numbers in an array: ``first`` or ``last``
            (``None``: named fields x, y, z, w, or decided with ``auto``).
    """

    name: str
    topic: str
    fields: tuple[str, ...]
    unit: str | None
    frame: str | None
    time_basis: TimeBasis
    convention: str = 'auto'
    scalar: str | None = None
    topics: tuple[str, ...] = ()
    pair_within_s: float = 0.0
    interpolate: bool = False


@dataclass(frozen=True)
class Mission:
    """A parsed mission file.

    Attributes:
        path: The file.
        name: The mission's name.
        streams: Measurement streams by name.
        raw: The whole TOML document (later stages read their own tables from it).
    """

    path: Path
    name: str
    streams: dict[str, StreamSpec]
    raw: dict


def suggest(word: str, options: Collection[str]) -> str:
    """``" (did you mean X?)"`` for the closest of ``options``, or nothing."""
    close = difflib.get_close_matches(word, sorted(options), n=1)
    return f' (did you mean {close[0]!r}?)' if close else ''


def _basis(path: Path, key: str, value: object) -> TimeBasis:
    try:
        return TimeBasis(value)
    except ValueError:
        raise MissionConfigError(
            path, key, 'one of "log", "publish", "header"', repr(value)
        ) from None


def _pairing(path: Path, where: str, table: dict) -> tuple[float, bool]:
    """``pair_within_s`` and ``interpolate``, checked (they mean nothing for a single topic)."""
    tol = table.get('pair_within_s', 0.0)
    interp = table.get('interpolate', False)
    if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 <= tol <= 3600:
        raise MissionConfigError(path, f'{where} pair_within_s', 'seconds, 0 to 3600', repr(tol))
    if not isinstance(interp, bool):
        raise MissionConfigError(path, f'{where} interpolate', 'true or false', repr(interp))
    return float(tol), interp


def load_mission(path: Path | str) -> Mission:
    """Parse and validate a mission file.

    Args:
        path: The TOML file.

    Returns:
        The mission.

    Raises:
        MissionConfigError: On a TOML syntax error (with its line), a missing or misspelled key,
            or a value of the wrong type; the message names the key.
    """
    path = check_input_file(path, 'mission file')
    try:
        doc = tomllib.loads(path.read_text(encoding='utf-8'))
    except tomllib.TOMLDecodeError as err:
        raise MissionConfigError(path, 'TOML', 'valid TOML', str(err)) from err
    mission = doc.get('mission', {})
    if not isinstance(mission, dict):
        raise MissionConfigError(path, 'mission', 'a table', type(mission).__name__)
    for key in mission:
        if key not in _MISSION_KEYS:
            raise MissionConfigError(
                path,
                f'[mission] {key}',
                f'one of {sorted(_MISSION_KEYS)}',
                repr(key) + suggest(key, _MISSION_KEYS),
            )
    for key in ('name', 'description', 'object_name', 'object_id', 'body_frame'):
        if key in mission and not (isinstance(mission[key], str) and mission[key].strip()):
            raise MissionConfigError(
                path, f'[mission] {key}', 'a non-empty string', repr(mission[key])
            )
    default_basis = _basis(path, '[mission] time_basis', mission.get('time_basis', 'log'))
    tables = doc.get('streams', {})
    if not isinstance(tables, dict):
        raise MissionConfigError(path, 'streams', 'a table of stream tables', type(tables).__name__)
    streams: dict[str, StreamSpec] = {}
    for name, table in tables.items():
        where = f'[streams.{name}]'
        if not isinstance(table, dict):
            raise MissionConfigError(path, where, 'a table', type(table).__name__)
        for key in table:
            if key not in _STREAM_KEYS:
                raise MissionConfigError(
                    path,
                    f'{where} {key}',
                    f'one of {sorted(_STREAM_KEYS)}',
                    repr(key) + suggest(key, _STREAM_KEYS),
                )
        topic = table.get('topic')
        topics = tuple(topic) if isinstance(topic, list) else ()
        if (
            topics
            and all(isinstance(t, str) and t for t in topics)
            and len(set(topics)) == len(topics)
        ):
            topic = topics[0]
        elif topics or not isinstance(topic, str) or not topic:
            raise MissionConfigError(
                path, f'{where} topic', 'a topic name, or a list of distinct topics', repr(topic)
            )
        pairing = _pairing(path, where, table)
        field = table.get('field')
        if isinstance(field, str):
            fields: tuple[str, ...] = (field,)
        elif isinstance(field, list) and field and all(isinstance(f, str) for f in field):
            fields = tuple(field)
        else:
            raise MissionConfigError(
                path, f'{where} field', 'a field path or a list of them', repr(field)
            )
        unit = table.get('unit')
        if unit is not None and (
            not isinstance(unit, str) or (unit not in UNIT_TO_SI and unit not in SI_UNITS)
        ):
            known = set(UNIT_TO_SI) | SI_UNITS
            raise MissionConfigError(
                path,
                f'{where} unit',
                f'one of {sorted(known)}',
                repr(unit) + (suggest(unit, known) if isinstance(unit, str) else ''),
            )
        frame = table.get('frame')
        if frame is not None and not isinstance(frame, str):
            raise MissionConfigError(path, f'{where} frame', 'a frame name (string)', repr(frame))
        basis = (
            _basis(path, f'{where} time_basis', table['time_basis'])
            if 'time_basis' in table
            else default_basis
        )
        convention = table.get('convention', 'auto')
        if convention not in CONVENTIONS:
            raise MissionConfigError(
                path, f'{where} convention', ' or '.join(f'"{c}"' for c in CONVENTIONS),
                repr(convention) + (suggest(convention, set(CONVENTIONS)) if isinstance(convention, str) else ''),
            )  # fmt: skip
        scalar = table.get('scalar')
        if scalar is not None and scalar not in SCALAR_ORDERS:
            raise MissionConfigError(path, f'{where} scalar', '"first" or "last"', repr(scalar))
        streams[name] = StreamSpec(
            name, topic, fields, unit, frame, basis, convention, scalar, topics, *pairing
        )
    return Mission(path, str(mission.get('name', path.stem)), streams, doc)


def mission_layouts(mission: Mission) -> Layout | None:
    """The layout of ``[log] layout`` (packets or a table, relative to the mission file), or ``None``."""
    log = mission.raw.get('log')
    if not isinstance(log, dict) or 'layout' not in log:
        return None
    name = log['layout']
    if not isinstance(name, str) or not name.strip():
        raise MissionConfigError(mission.path, '[log] layout', 'a layout file name', repr(name))
    return read_layout(mission.path.parent / name)


def _recorded_unit(parts: list[tuple[Stream, list[str]]]) -> str | None:
    """The unit the log itself gives every chosen column (a parameter table's), if one."""
    units = {s.units.get(c) for s, cols in parts for c in cols}
    unit = units.pop() if len(units) == 1 else None
    return unit if unit in UNIT_TO_SI or unit in SI_UNITS else None


def _paired_stream(
    log: Path | str, mission: Mission, spec: StreamSpec, raw: Pass, warnings: list
) -> Stream | None:
    """The stream of a spec of several topics, paired (``ingest.stream_pairing``), in SI."""
    missing = [t for t in spec.topics if t not in raw.streams]
    if missing:
        raise MissionConfigError(
            mission.path, f'[streams.{spec.name}] topic', f'topics present in {Path(log).name}',
            repr(missing[0]),
        )  # fmt: skip
    parts = []
    for t in spec.topics:
        src = raw.streams[t].with_time_basis(spec.time_basis)
        keep = [p for p in src.columns if any(p == f or p.startswith(f + '.') for f in spec.fields)]
        parts.append((src, keep))
    paired = pair_streams(
        parts, tolerance_ns=round(spec.pair_within_s * 1e9), interpolate=spec.interpolate
    )
    if paired.dropped:
        warnings.append(
            Notice(
                Path(log),
                f'[streams.{spec.name}]: {paired.dropped} epochs of {spec.topic} without a sample '
                f'of every other topic within {spec.pair_within_s:g} s: dropped',
            )
        )
    columns = paired.columns
    unit = spec.unit or _recorded_unit(parts)
    if unit in UNIT_TO_SI:
        unit, factor = UNIT_TO_SI[unit]
        columns = {p: v * factor for p, v in columns.items()}
    first = raw.streams[spec.topic]
    return Stream.from_columns(
        spec.name, paired.t_ns, columns, first.source, header_stamp_ns=paired.t_ns,
        time_basis=spec.time_basis, units=dict.fromkeys(columns, unit) if unit else {}, frame=spec.frame,
    )  # fmt: skip


def read_mission_pass(
    log: Path | str,
    mission: Mission,
    *,
    types: tuple[Path | str, ...] = (),
    optional: Collection[str] = (),
) -> Pass:
    """Read the measurement streams a mission names from a log, in SI units.

    Args:
        log: The recorded pass.
        mission: The mission.
        types: User-supplied message definitions.
        optional: Streams that may be missing from the log: left out with a warning in the
            pass's ``warnings`` instead of an error.

    Returns:
        A pass whose streams are named by measurement.

    Raises:
        MissionConfigError: If a stream's field is not in its topic's type, or the topic of a
            stream not in ``optional`` is absent from the log.
    """
    topics = sorted({t for s in mission.streams.values() for t in (s.topics or (s.topic,))})
    layouts = mission_layouts(mission)
    fields = {
        t: [f for s in mission.streams.values() if t in (s.topics or (s.topic,)) for f in s.fields]
        for t in topics
    }
    try:
        raw = read_pass(log, topics, fields, types=types, layouts=layouts)
    except FieldError as err:
        spec = next(s for s in mission.streams.values() if err.field in s.fields)
        raise MissionConfigError(
            mission.path,
            f'[streams.{spec.name}] field',
            f'a field of {err.msgtype}',
            f'{err.field!r} ({err})',
        ) from err
    streams = {}
    warnings = list(raw.warnings)
    for spec in mission.streams.values():
        if spec.topics:
            stream = _paired_stream(log, mission, spec, raw, warnings)
            if stream is not None:
                streams[spec.name] = stream
            continue
        if spec.topic not in raw.streams and spec.name in optional:
            # a sensor that never reported (off, or its target hidden all pass): said, not fatal
            warnings.append(
                Notice(Path(log), f'[streams.{spec.name}]: no message on {spec.topic} in this log')
            )
            continue
        if spec.topic not in raw.streams:
            raise MissionConfigError(
                mission.path,
                f'[streams.{spec.name}] topic',
                f'a topic present in {Path(log).name}',
                repr(spec.topic),
            )
        src = raw.streams[spec.topic]
        keep = [p for p in src.columns if any(p == f or p.startswith(f + '.') for f in spec.fields)]
        columns = {p: src.columns[p] for p in keep}
        unit = spec.unit or _recorded_unit([(src, keep)])
        if unit in UNIT_TO_SI:
            unit, factor = UNIT_TO_SI[unit]
            columns = {p: np.asarray(v, dtype=np.float64) * factor for p, v in columns.items()}
        frame = spec.frame or (src.frame_ids[0] if len(src.frame_ids) == 1 else None)
        stream = replace(
            src,
            name=spec.name,
            columns=columns,
            units=dict.fromkeys(columns, unit) if unit else {},
            frame=frame,
        )
        streams[spec.name] = stream.with_time_basis(spec.time_basis)
    return Pass(raw.path, raw.format, streams, warnings)


__all__ = [
    'CONVENTIONS',
    'SCALAR_ORDERS',
    'UNIT_TO_SI',
    'Mission',
    'StreamSpec',
    'load_mission',
    'mission_layouts',
    'read_mission_pass',
    'suggest',
]
