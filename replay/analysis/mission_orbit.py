"""The mission's orbit, built from its ``[orbit]`` table and checked to cover the pass.

``[orbit] stream = NAME`` reads the position/velocity stream of the log (``[streams.NAME]``,
six columns: position then velocity, or ``velocity_stream`` for the velocity); ``tle``,
``oem`` and ``elements`` are read as ``sensors.orbit_config`` says. An orbit that does not
cover the gyro's span, even with its extrapolation, is an error naming the mission file, the
key and the first uncovered epoch in UTC.
"""

from __future__ import annotations

import numpy as np

from ingest.errors import MissionConfigError
from ingest.mission import Mission
from ingest.stream import Pass
from replay.analysis.replay_types import sorted_values
from sensors.orbit import OrbitSource
from sensors.orbit_config import ORBIT_SOURCES, orbit_from_table
from sensors.sampled_orbit import SampledOrbit
from sensors.timescales import utc_text


def orbit_streams(mission: Mission) -> list[str]:
    """The streams the ``[orbit]`` table reads (none for tle, oem, elements)."""
    table = mission.raw.get('orbit') or {}
    return [table[k] for k in ('stream', 'velocity_stream') if isinstance(table.get(k), str)]


def mission_orbit(mission: Mission, recorded: Pass, epochs_ns: np.ndarray) -> OrbitSource:
    """The ``[orbit]`` source, covering ``epochs_ns`` (the gyro's epochs).

    Raises:
        MissionConfigError: No ``[orbit]``, a stream it names absent from the log, or an orbit
            that leaves part of the span uncovered.
    """
    table = mission.raw.get('orbit')
    if not isinstance(table, dict):
        raise MissionConfigError(
            mission.path, '[orbit]', f'an orbit table ({", ".join(ORBIT_SOURCES)})', 'none'
        )
    for key, name in zip(('stream', 'velocity_stream'), orbit_streams(mission), strict=False):
        if name not in mission.streams or name not in recorded:
            where = 'a [streams.*] table' if name not in mission.streams else 'messages in the log'
            raise MissionConfigError(
                mission.path, f'[orbit] {key}', f'a position/velocity stream with {where}', repr(name)
            )  # fmt: skip
    orbit = orbit_from_table(table, mission.path, lambda n: sorted_values(recorded[n]))
    if isinstance(orbit, SampledOrbit):
        _check_coverage(mission, orbit, np.sort(np.asarray(epochs_ns, dtype=np.int64)))
    return orbit


def _check_coverage(mission: Mission, orbit: SampledOrbit, epochs_ns: np.ndarray) -> None:
    outside = orbit.uncovered(epochs_ns)
    if not outside.any():
        return
    first = int(epochs_ns[outside][0])
    span_ns = (int(epochs_ns[0]), int(epochs_ns[-1]))
    key = 'stream' if 'stream' in mission.raw['orbit'] else 'oem'
    raise MissionConfigError(
        mission.path, f'[orbit] {key}',
        f'an orbit covering the pass {utc_text(span_ns[0], 3)} to {utc_text(span_ns[1], 3)} '
        f'(samples extrapolated by extrapolate_s = {orbit.extrapolate_s:g} s)',
        f'samples from {utc_text(int(orbit.t_ns[0]), 3)} to {utc_text(int(orbit.t_ns[-1]), 3)}; '
        f'first uncovered epoch {utc_text(first, 3)}',
    )  # fmt: skip


__all__ = ['mission_orbit', 'orbit_streams']
