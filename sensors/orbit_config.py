"""The ``[orbit]`` table of a mission file: where the spacecraft is.

One of::

    [orbit]
    tle = ["1 25544U ...", "2 25544 ..."]

    [orbit]
    oem = "ephemeris.oem"            # CCSDS OEM (KVN), relative to the mission file

    [orbit.elements]                 # osculating, GCRF, propagated with J2
    epoch = "2026-06-21T06:00:00Z"
    a_km = 7078.0
    e = 0.001
    i_deg = 98.2
    raan_deg = 0.0
    argp_deg = 0.0
    mean_anomaly_deg = 0.0
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sensors.errors import SensorConfigError
from sensors.orbit import KeplerJ2Orbit, OrbitSource, TleOrbit, read_oem
from sensors.timescales import utc_ns_from_iso

_ELEMENTS = ('epoch', 'a_km', 'e', 'i_deg', 'raan_deg', 'argp_deg', 'mean_anomaly_deg')


def orbit_from_table(table: dict[str, Any], path: Path | str | None = None) -> OrbitSource:
    """Build the orbit source an ``[orbit]`` table describes.

    Raises:
        SensorConfigError: Naming the key, when the table is missing one or ill-typed.
    """
    base = Path(path).parent if path is not None else Path('.')

    def fail(key: str, expected: str, found: object) -> SensorConfigError:
        return SensorConfigError(path, 'orbit', key, expected, repr(found)).with_table('orbit')

    kinds = [k for k in ('tle', 'oem', 'elements') if k in table]
    if len(kinds) != 1:
        raise fail('tle | oem | elements', 'exactly one orbit source', sorted(table))
    kind = kinds[0]
    if kind == 'tle':
        lines = table['tle']
        if not (
            isinstance(lines, list) and len(lines) == 2 and all(isinstance(x, str) for x in lines)
        ):
            raise fail('tle', 'two TLE lines', lines)
        return TleOrbit(lines[0], lines[1])
    if kind == 'oem':
        name = table['oem']
        if not isinstance(name, str):
            raise fail('oem', 'a file name', name)
        segments = read_oem(base / name)
        if not segments:
            raise fail('oem', 'an OEM with at least one data segment', name)
        return segments[0]
    el = table['elements']
    if not isinstance(el, dict) or any(k not in el for k in _ELEMENTS):
        raise fail('elements', f'a table with {", ".join(_ELEMENTS)}', el)
    try:
        epoch = utc_ns_from_iso(str(el['epoch']))
    except ValueError:
        raise fail('elements.epoch', 'an ISO-8601 UTC epoch', el['epoch']) from None
    return KeplerJ2Orbit.from_elements(
        epoch,
        float(el['a_km']) * 1e3,
        float(el['e']),
        np.radians(el['i_deg']),
        np.radians(el['raan_deg']),
        np.radians(el['argp_deg']),
        np.radians(el['mean_anomaly_deg']),
    )


__all__ = ['orbit_from_table']
