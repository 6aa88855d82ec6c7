"""``[prediction] timeline = FILE``: an attitude timeline read from TOML (``docs/attitude-timeline.md``).

::

    [slew]
    kind = "eigenaxis"          # eigenaxis (rest-to-rest, bang-coast-bang) | smooth
    max_rate_deg_s = 0.5
    max_accel_deg_s2 = 0.02
    duration_s = 300.0          # smooth only (default: the shortest cubic within the limits)

    [[leg]]
    name = "nadir"
    law = "nadir"               # any [prediction] law, with its keys
    start = "2026-06-21T06:00:00Z"

    [[leg]]
    name = "sun in eclipse"
    law = "inertial"
    body_from_gcrf = [0.0, 0.0, 0.0, 1.0]
    trigger = "eclipse_entry"   # instead of start: the first eclipse entry (or exit) after the
    after_s = 30.0              # previous leg's start, plus after_s

    [[leg]]
    name = "downlink"
    law = "nadir"
    mode = "NADIR"              # the onboard mode it flies in (a name or an integer code)
    trigger = "station_rise"    # or station_set: the spacecraft rising above (setting below)
    station = { latitude_deg = 43.56, longitude_deg = 1.48, height_m = 150.0, min_elevation_deg = 5.0 }

A trigger is found on the orbit on a 1 s grid and refined by bisection to 1 ms: eclipses by
``sensors.targets.in_eclipse`` (the middle of the penumbra), a station's pass by
``sensors.targets.StationTarget`` (elevation above the WGS84 horizon, ITRF through
``sensors.earth_rotation``). Errors name the file and the leg's key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ingest.errors import MissionConfigError
from ingest.input_files import check_input_file
from replay.prediction.attitude_provider import AttitudeProvider
from replay.prediction.attitude_timeline import SLEW_KINDS, AttitudeTimeline, Leg, SlewRule
from sensors.orbit import OrbitSource
from sensors.scene import Scene
from sensors.targets import StationTarget, in_eclipse
from sensors.timescales import utc_ns_from_iso

TRIGGERS = ('eclipse_entry', 'eclipse_exit', 'station_rise', 'station_set')
_STATION_KEYS = {'latitude_deg', 'longitude_deg', 'height_m', 'min_elevation_deg'}
_SEARCH_S = 2 * 86_400
_SLEW_KEYS = {'kind', 'max_rate_deg_s', 'max_accel_deg_s2', 'duration_s', 'mode'}
_LEG_KEYS = ('name', 'start', 'trigger', 'after_s', 'station', 'mode')


def _number(path: Path, key: str, value: object, low: float, high: float) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and low < value <= high
    if not ok or not math.isfinite(float(value)):
        raise MissionConfigError(path, key, f'a number in ({low:g}, {high:g}]', repr(value))
    return float(value)


def slew_rule(path: Path, table: object) -> SlewRule:
    """The ``[slew]`` table, checked."""
    if not isinstance(table, dict):
        raise MissionConfigError(path, '[slew]', 'a table', repr(table))
    unknown = set(table) - _SLEW_KEYS
    if unknown:
        raise MissionConfigError(
            path, '[slew]', ', '.join(sorted(_SLEW_KEYS)), ', '.join(sorted(unknown))
        )
    kind = table.get('kind', 'eigenaxis')
    if kind not in SLEW_KINDS:
        raise MissionConfigError(path, '[slew] kind', ' or '.join(SLEW_KINDS), repr(kind))
    rate = _number(path, '[slew] max_rate_deg_s', table.get('max_rate_deg_s', 1.0), 0, 90)
    accel = _number(path, '[slew] max_accel_deg_s2', table.get('max_accel_deg_s2', 0.05), 0, 90)
    duration = table.get('duration_s')
    if duration is not None:
        duration = _number(path, '[slew] duration_s', duration, 0, 86_400)
    mode = _mode(path, '[slew] mode', table.get('mode'))
    return SlewRule(kind, math.radians(rate), math.radians(accel), duration, mode)


def _mode(path: Path, key: str, value: object) -> str | None:
    """An onboard mode: a name or an integer code (as text), or ``None``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, str | int) or str(value).strip() == '':
        raise MissionConfigError(path, key, 'a mode name or an integer code', repr(value))
    return str(value).strip()


def _first_edge(
    orbit: OrbitSource, after_ns: int, state: Callable[[Scene], NDArray[np.bool_]], rising: bool
) -> int | None:
    """The first epoch after ``after_ns`` where ``state`` turns on (or off), to 1 ms.

    ``None`` within two days: a 1 s grid in 6-hour chunks, then bisection.
    """
    for chunk in range(0, _SEARCH_S, 6 * 3600):
        t = after_ns + (chunk + np.arange(6 * 3600 + 1)) * 1_000_000_000
        on = state(Scene.from_orbit(orbit, t))
        edges = np.flatnonzero((~on[:-1] & on[1:]) if rising else (on[:-1] & ~on[1:]))
        if edges.size:
            lo, hi = int(t[edges[0]]), int(t[edges[0] + 1])
            while hi - lo > 1_000_000:
                mid = (lo + hi) // 2
                is_on = bool(state(Scene.from_orbit(orbit, np.array([mid])))[0])
                lo, hi = (mid, hi) if is_on != rising else (lo, mid)
            return hi
    return None


def _station(path: Path, where: str, table: object) -> StationTarget:
    """A ``station = {latitude_deg, longitude_deg, height_m, min_elevation_deg}`` table."""
    if not isinstance(table, dict):
        raise MissionConfigError(
            path, f'{where} station', 'a table {latitude_deg, longitude_deg, ...}', repr(table)
        )
    unknown = set(table) - _STATION_KEYS
    if unknown:
        raise MissionConfigError(
            path,
            f'{where} station.{sorted(unknown)[0]}',
            ', '.join(sorted(_STATION_KEYS)),
            'another key',
        )
    for key in ('latitude_deg', 'longitude_deg'):
        if key not in table:
            raise MissionConfigError(path, f'{where} station.{key}', 'a number of degrees', 'none')
    lat = _number(path, f'{where} station.latitude_deg', table['latitude_deg'], -90, 90)
    lon = _number(path, f'{where} station.longitude_deg', table['longitude_deg'], -360, 360)
    height = _number(path, f'{where} station.height_m', table.get('height_m', 0.0), -500, 9000)
    mask = _number(
        path, f'{where} station.min_elevation_deg', table.get('min_elevation_deg', 5.0), -5, 89
    )
    return StationTarget(math.radians(lat), math.radians(lon), height, math.radians(mask))


def _leg_start(
    path: Path, where: str, table: dict, orbit: OrbitSource, previous_ns: int | None
) -> int:
    if ('start' in table) == ('trigger' in table):
        raise MissionConfigError(path, where, 'either start or trigger', 'both or neither')
    if 'start' in table:
        try:
            return utc_ns_from_iso(str(table['start']))
        except ValueError:
            raise MissionConfigError(
                path, f'{where} start', 'an ISO-8601 UTC epoch', repr(table['start'])
            ) from None
    trigger = table['trigger']
    if trigger not in TRIGGERS:
        raise MissionConfigError(path, f'{where} trigger', ' or '.join(TRIGGERS), repr(trigger))
    if previous_ns is None:
        raise MissionConfigError(
            path, f'{where} trigger', 'a leg before it to search from', 'the first leg'
        )
    after = _number(path, f'{where} after_s', table.get('after_s', 1e-9), -3600, 86_400)
    if trigger.startswith('station'):
        station = _station(path, where, table.get('station'))
        edge = _first_edge(orbit, previous_ns, station.visible, trigger == 'station_rise')
        what = f'a {trigger.replace("_", " ")} above {math.degrees(station.min_elevation_rad):g}°'
    else:
        edge = _first_edge(orbit, previous_ns, in_eclipse, trigger == 'eclipse_entry')
        what = f'an {trigger}'
    if edge is None:
        raise MissionConfigError(
            path, f'{where} trigger', f'{what} within two days', 'none on the orbit'
        )
    return edge + round(after * 1e9)


def read_timeline(path: Path, orbit: OrbitSource, law_provider) -> AttitudeTimeline:
    """The timeline of a TOML file; ``law_provider(table, where)`` builds each leg's law.

    Raises:
        MissionConfigError: Naming the file and the key: an unknown key, a leg without a law,
            overlapping legs, a slew that cannot fit between two legs.
    """
    check_input_file(path, 'attitude timeline')
    try:
        doc = tomllib.loads(path.read_text(encoding='utf-8'))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise MissionConfigError(path, 'TOML', 'a TOML attitude timeline', str(err)) from None
    unknown = set(doc) - {'slew', 'leg'}
    if unknown:
        raise MissionConfigError(
            path, ', '.join(sorted(unknown)), '[slew] and [[leg]] tables', 'other keys'
        )
    rule = slew_rule(path, doc.get('slew', {}))
    tables = doc.get('leg')
    if not isinstance(tables, list) or not tables:
        raise MissionConfigError(path, '[[leg]]', 'one [[leg]] table or more', repr(tables))
    legs: list[Leg] = []
    for k, table in enumerate(tables):
        where = f'[[leg]] {k + 1}'
        if not isinstance(table, dict):
            raise MissionConfigError(path, where, 'a table', repr(table))
        name = table.get('name', f'leg {k + 1}')
        law_table = {key: v for key, v in table.items() if key not in _LEG_KEYS}
        provider: AttitudeProvider = law_provider(law_table, f'{where} ({name}) law')
        start = _leg_start(
            path, f'{where} ({name})', table, orbit, legs[-1].start_ns if legs else None
        )
        mode = _mode(path, f'{where} ({name}) mode', table.get('mode'))
        legs.append(Leg(str(name), start, provider, mode))
    try:
        return AttitudeTimeline(legs, rule)
    except ValueError as err:
        raise MissionConfigError(
            path, '[[leg]]', 'legs in time order, each slew done before the next leg', str(err)
        ) from None


__all__ = ['TRIGGERS', 'read_timeline', 'slew_rule']
