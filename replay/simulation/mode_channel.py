"""The onboard mode a simulated spacecraft reports: the flown timeline's leg (or slew) mode, coded.

A scenario flying an ``AttitudeTimeline`` whose legs name their modes publishes them on
``/aocs/mode`` (``std_msgs/msg/UInt8``, 1 Hz, log time only) as integer codes, numbered in
order of first appearance from 1; the mission file declares the codes (``[compare]
mode_codes``) so that the replay reads them back as names.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from replay.prediction.attitude_timeline import AttitudeTimeline

MODE_TOPIC = '/aocs/mode'
MODE_RATE_HZ = 1.0


def mode_codes(flown: object) -> dict[str, int]:
    """The codes of the modes ``flown`` names (empty unless a timeline with modes)."""
    if not isinstance(flown, AttitudeTimeline):
        return {}
    names = dict.fromkeys(m for m in flown.modes if m is not None)
    return {name: k + 1 for k, name in enumerate(names)}


def mode_channel(
    flown: AttitudeTimeline, t_ns: NDArray[np.int64], store: Any
) -> tuple[str, str, NDArray[np.int64], NDArray[np.uint8], str] | None:
    """The ``/aocs/mode`` channel at ``t_ns`` (topic, type, log times, CDR rows, frame)."""
    codes = mode_codes(flown)
    if not codes:
        return None
    msgtype = 'std_msgs/msg/UInt8'
    cls = store.types[msgtype]
    # one CDR row per code (0: no mode planned there), picked per epoch
    table = np.array(
        [np.frombuffer(bytes(store.serialize_cdr(cls(data=c), msgtype)), np.uint8)
         for c in range(max(codes.values()) + 1)]
    )  # fmt: skip
    flown_modes = flown.mode_at(t_ns)
    coded = np.array([codes.get(m, 0) if m is not None else 0 for m in flown_modes], np.int64)
    return MODE_TOPIC, msgtype, np.asarray(t_ns, np.int64), table[coded], ''


def mode_stream_toml(flown: object) -> tuple[str, str]:
    """The mission's ``[streams.aocs_mode]`` table and its ``[compare]`` lines ('' without modes)."""
    codes = mode_codes(flown)
    if not codes:
        return '', ''
    named = ', '.join(f'{name} = {code}' for name, code in codes.items())
    stream = f'[streams.aocs_mode]\ntopic = "{MODE_TOPIC}"\nfield = "data"\ntime_basis = "log"\n'
    return stream, f'mode = "aocs_mode"\nmode_codes = {{ {named} }}\n'


__all__ = ['MODE_RATE_HZ', 'MODE_TOPIC', 'mode_channel', 'mode_codes', 'mode_stream_toml']
