"""The ``[orbit]`` table of a mission file: where the spacecraft is.

One of::

    [orbit]
    tle = ["1 25544U ...", "2 25544 ..."]

    [orbit]
    oem = "ephemeris.oem"            # CCSDS OEM (KVN), relative to the mission file

    [orbit]
    stream = "gnss"                  # a position/velocity stream of the log ([streams.gnss])
    frame = "itrf"                   # gcrf | itrf (Earth-fixed); default gcrf
    extrapolate_s = 60.0             # two-body + J2 past either end, at most this long
    max_gap_s = 120.0                # longer gaps between samples: no orbit (expected outage)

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

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sensors.errors import SensorConfigError
from sensors.orbit import KeplerJ2Orbit, OrbitSource, TleOrbit, read_oem
from sensors.sampled_orbit import SampledOrbit
from sensors.timescales import utc_ns_from_iso

_ELEMENTS = ('epoch', 'a_km', 'e', 'i_deg', 'raan_deg', 'argp_deg', 'mean_anomaly_deg')
ORBIT_SOURCES = ('tle', 'oem', 'elements', 'stream')
#: Defaults of the sampled sources: 60 s of two-body + J2 past either end; a GNSS stream's
#: gaps over 120 s are not interpolated (a cubic Hermite across 120 s in LEO is off by ~16 m,
#: 2e-6 rad in the nadir direction), an OEM's never (its sampling is the producer's choice).
EXTRAPOLATE_S = 60.0
STREAM_MAX_GAP_S = 120.0

#: Epochs (N,) int64 ns and values (N, k) of a named stream of the log.
StreamValues = Callable[[str], tuple[Any, Any]]


def orbit_from_table(
    table: dict[str, Any],
    path: Path | str | None = None,
    streams: StreamValues | None = None,
) -> OrbitSource:
    """Build the orbit source an ``[orbit]`` table describes.

    Args:
        table: The ``[orbit]`` table.
        path: The mission file (an OEM is relative to it).
        streams: For ``stream = NAME``: the recorded stream's epochs and values, SI.

    Raises:
        SensorConfigError: Naming the key, when the table is missing one or ill-typed.
    """
    base = Path(path).parent if path is not None else Path('.')

    def fail(key: str, expected: str, found: object) -> SensorConfigError:
        return SensorConfigError(path, 'orbit', key, expected, repr(found)).with_table('orbit')

    kinds = [k for k in ORBIT_SOURCES if k in table]
    if len(kinds) != 1:
        raise fail(' | '.join(ORBIT_SOURCES), 'exactly one orbit source', sorted(table))
    kind = kinds[0]
    if kind == 'stream':
        return _stream_orbit(table, streams, fail)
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
        seg = segments[0]
        return SampledOrbit(
            seg.t_ns, seg.r_gcrf, seg.v_gcrf,
            float(table.get('extrapolate_s', EXTRAPOLATE_S)),
            float(table.get('max_gap_s', np.inf)),
        )  # fmt: skip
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


def _stream_orbit(table: dict[str, Any], streams: StreamValues | None, fail) -> SampledOrbit:
    """``stream`` (position then velocity, 6 columns) or ``stream`` + ``velocity_stream``."""
    name = table['stream']
    if not isinstance(name, str) or streams is None:
        raise fail('stream', 'the name of a position/velocity stream', name)
    t, values = streams(name)
    values = np.asarray(values, dtype=np.float64)
    if 'velocity_stream' in table:
        t_v, vel = streams(table['velocity_stream'])
        vel = np.asarray(vel, dtype=np.float64)
        if vel.shape[1] != 3 or values.shape[1] != 3:
            raise fail(
                'velocity_stream', 'two streams of three components', (values.shape, vel.shape)
            )
        # the two messages of one fix share its epoch; others are not paired
        common, i, j = np.intersect1d(t, t_v, return_indices=True)
        t, values = common, np.hstack([values[i], vel[j]])
    if values.ndim != 2 or values.shape[1] != 6:
        raise fail('stream', f'position and velocity (6 columns) in [streams.{name}]',
                   f'{values.shape[-1]} columns')  # fmt: skip
    try:
        return SampledOrbit.from_samples(
            t, values[:, :3], values[:, 3:6],
            frame=str(table.get('frame', 'gcrf')),
            extrapolate_s=float(table.get('extrapolate_s', EXTRAPOLATE_S)),
            max_gap_s=float(table.get('max_gap_s', STREAM_MAX_GAP_S)),
        )  # fmt: skip
    except ValueError as err:
        raise fail('stream', f'at least two finite samples in [streams.{name}]', str(err)) from None


__all__ = ['EXTRAPOLATE_S', 'ORBIT_SOURCES', 'STREAM_MAX_GAP_S', 'orbit_from_table']
