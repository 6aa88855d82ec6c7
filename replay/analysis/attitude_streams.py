"""A pass's attitude streams read as ``body_from_gcrf`` scalar-last, as declared or as detected.

The attitude streams are the quaternion sensors of ``[filter.sensors]`` (a star tracker) and
the ``[compare]`` streams (``truth``, ``onboard``). Each stream's ``[streams.NAME]`` table may
declare ``convention`` (``body_from_gcrf``, ``gcrf_from_body`` or ``auto``, the default) and,
for four numbers in an array, ``scalar`` (``first`` or ``last``); a quaternion decoded from
named fields (x, y, z, w) is scalar-last by construction.

Every stream is checked against the gyro (``reconstruct.attitude_conventions``) whatever is
declared: ``auto`` takes the reading the gyro decides; where the motion is too slow to
decide, the ``header.frame_id`` decides if it names GCRF (the ROS reading of an orientation
in a frame: ``gcrf_from_body``) or the body (``body_from_gcrf``), and otherwise the replay
stops with the evidence and asks for a declaration; a declaration the gyro contradicts is
kept (the user said so) and reported as a ``convention_mismatch`` warning event.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ingest.errors import MissionConfigError
from ingest.mission import Mission
from ingest.stream import Pass
from reconstruct.attitude_conventions import (
    DECISIVE_RATIO,
    DIRECTIONS,
    SCALARS,
    ConventionDecision,
    body_from_gcrf_xyzw,
    detect_convention,
    fit_bound,
)
from replay.analysis.sensor_frames import BODY_FRAMES as _BODY_FRAMES
from replay.analysis.sensor_frames import GCRF_FRAMES as _GCRF_FRAMES
from sensors.quaternions import rotate_xyzw


@dataclass(frozen=True)
class StreamConvention:
    """How one attitude stream was read, and why.

    Attributes:
        stream: The ``[streams.NAME]`` name.
        scalar, direction: The reading used.
        source: ``declared``, ``detected`` or ``frame_id`` (the hint decided it).
        declared: What the mission file says (``auto`` when nothing).
        detection: What the gyro says.
        contradicted: A declaration the gyro decides against.
        sensor_frame: The sensor frame the quaternions were of (turned into the body's with
            its ``/tf_static`` mounting), or None.
    """

    stream: str
    scalar: str
    direction: str
    source: str
    declared: str
    detection: ConventionDecision
    contradicted: bool
    sensor_frame: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the reading, its source and the evidence."""
        return {
            'stream': self.stream, 'scalar': self.scalar, 'direction': self.direction,
            'source': self.source, 'declared': self.declared, 'contradicted': self.contradicted,
            'sensor_frame': self.sensor_frame, 'detection': self.detection.as_dict(),
        }  # fmt: skip


def attitude_stream_names(mission: Mission, quaternion_sensors: list[str]) -> list[str]:
    """The quaternion sensors' streams and the ``[compare]`` streams, each once."""
    compare = mission.raw.get('compare') or {}
    names = [*quaternion_sensors, *(compare.get(k) for k in ('truth', 'onboard'))]
    return list(dict.fromkeys(n for n in names if isinstance(n, str) and n in mission.streams))


def _named_xyzw(columns: list[str]) -> bool:
    return len(columns) >= 4 and [c.rsplit('.', 1)[-1] for c in columns[:4]] == ['x', 'y', 'z', 'w']


def _frame_hint(frame_ids: tuple[str, ...], frame: str | None) -> str | None:
    names = {f.lower().lstrip('/') for f in (*frame_ids, frame or '') if f}
    if names and names <= _GCRF_FRAMES:
        return 'gcrf_from_body'  # ROS: an orientation of the body in the frame named
    if names and names <= _BODY_FRAMES:
        return 'body_from_gcrf'
    return None


def read_attitude_stream(
    mission: Mission,
    recorded: Pass,
    name: str,
    gyro: tuple[NDArray[np.int64], NDArray[np.float64]],
    values: tuple[NDArray[np.int64], NDArray[np.float64]],
    witness: Witness | None = None,
    mounting: tuple[str, Rotation] | None = None,
) -> tuple[NDArray[np.float64], StreamConvention]:
    """One attitude stream's rows as ``body_from_gcrf`` (x, y, z, w), and how it was read.

    ``mounting``: the sensor frame the quaternions are of and ``body_from_sensor``
    (``replay.analysis.sensor_frames``); each reading is turned into the body's with it.

    Raises:
        MissionConfigError: A declared ``scalar`` on named x, y, z, w fields; fewer than four
            values; or ``auto`` where neither the gyro nor the frame decides (the message
            carries the evidence and names the key to declare).
    """
    spec = mission.streams[name]
    stream = recorded[name]
    where = f'[streams.{name}]'
    t, v = values
    columns = list(stream.columns)
    if v.shape[1] < 4:
        raise MissionConfigError(
            mission.path, f'{where} field', 'four quaternion values', f'{v.shape[1]} columns'
        )
    named = _named_xyzw(columns)
    if named and spec.scalar == 'first':
        raise MissionConfigError(
            mission.path, f'{where} scalar', 'no scalar key: the fields are named x, y, z, w',
            repr(spec.scalar),
        )  # fmt: skip
    scalars = ('last',) if named else SCALARS
    body_from_sensor = mounting[1] if mounting else None
    detection = detect_convention(
        gyro[0], gyro[1], t, v, scalars=scalars, directions=DIRECTIONS,
        body_from_sensor=body_from_sensor,
    )  # fmt: skip
    if not detection.decided and detection.fits and witness is not None:
        detection = witness(t, v, detection, body_from_sensor)
    declared = spec.convention
    scalar = 'last' if named else spec.scalar
    direction = None if declared == 'auto' else declared
    if declared == 'auto' and detection.evidence and not detection.fits:
        raise MissionConfigError(
            mission.path, f'{where} convention', 'a quaternion reading the gyro agrees with',
            detection.reason,
        )  # fmt: skip
    if direction is not None and scalar is not None:
        source = 'declared'
    elif (
        detection.decided
        and (scalar is None or scalar == detection.scalar)
        and (direction is None or direction == detection.direction)
    ):
        scalar, direction, source = detection.scalar, detection.direction, 'detected'
    else:
        scalar, direction, source = _fallback(
            mission, where, stream, spec, scalar, direction, detection
        )
    contradicted = detection.decided and (detection.scalar, detection.direction) != (
        scalar,
        direction,
    )
    convention = StreamConvention(
        name, scalar, direction, source, declared, detection, contradicted,
        mounting[0] if mounting else None,
    )  # fmt: skip
    return _to_body(v, scalar, direction, body_from_sensor), convention


def _to_body(
    v: NDArray[np.float64], scalar: str, direction: str, body_from_sensor: Rotation | None
) -> NDArray[np.float64]:
    """Rows read as ``scalar``/``direction``, turned into the body's by a mounting if any."""
    q = body_from_gcrf_xyzw(v, scalar, direction)
    if body_from_sensor is None:
        return q
    ok = np.all(np.isfinite(q), axis=1)
    q[ok] = (body_from_sensor * Rotation.from_quat(q[ok])).as_quat()
    return q


#: A second opinion where the gyro cannot tell: (epochs, values, undecided, mounting) → decision.
Witness = Callable[..., ConventionDecision]


def direction_witness(
    sensors: list[tuple[str, NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]],
) -> Witness:
    """The vector sensors as a witness: the reading under which they see their targets.

    A spin about an axis fixed in the body and in GCRF leaves the gyro unable to tell a
    reading from its conjugate (and, for four numbers in an array, from a reordering): each
    explains the increments with a constant offset. A measured direction is not fooled:
    under the right reading the sensor's body vector is its GCRF reference rotated into the
    body, under a wrong one it is tens of degrees off. Each fitting reading's median angle
    over the sensors' epochs (each paired with the nearest quaternion within 1 s) decides when
    it is ``DECISIVE_RATIO`` times smaller than the next and under 10°.

    Args:
        sensors: For each vector sensor: its name, epochs (int64 ns), measured unit vectors in
            body axes (N, 3) and the reference unit vectors in GCRF at those epochs (N, 3).
    """

    def witness(
        t: NDArray[np.int64], v: NDArray[np.float64], undecided: ConventionDecision,
        body_from_sensor: Rotation | None = None,
    ):  # fmt: skip
        fitting = [
            e for e in undecided.evidence if e.scatter_rad_s <= fit_bound(undecided.rms_rate_rad_s)
        ]
        scores = []
        for e in fitting:
            q = _to_body(v, e.scalar, e.direction, body_from_sensor)
            angles = []
            for _, ts, body, ref in sensors:
                k = np.clip(np.searchsorted(t, ts), 1, len(t) - 1)
                k = np.where(np.abs(t[k - 1] - ts) < np.abs(t[k] - ts), k - 1, k)
                near = (np.abs(t[k] - ts) <= 1_000_000_000) & np.all(np.isfinite(q[k]), axis=1)
                if near.sum() < 10:
                    continue
                seen = rotate_xyzw(q[k[near]], ref[near])
                cos = np.einsum('ij,ij->i', seen, body[near])
                angles.append(np.arccos(np.clip(cos, -1.0, 1.0)))
            if angles:
                scores.append((float(np.median(np.concatenate(angles))), e))
        scores.sort(key=lambda x: x[0])
        names = ', '.join(n for n, *_ in sensors)
        if (
            len(scores) < 2
            or scores[0][0] * DECISIVE_RATIO > scores[1][0]
            or scores[0][0] > np.radians(10)
        ):
            return undecided
        (best, e), (next_angle, _) = scores[0], scores[1]
        reason = (
            f'{e.direction}, scalar {e.scalar}: the gyro cannot tell ({undecided.reason}); '
            f'{names} see their targets at a median {np.degrees(best):.2f}° under this reading, '
            f'{np.degrees(next_angle):.1f}° under the next'
        )
        return replace(
            undecided, scalar=e.scalar, direction=e.direction, decided=True, reason=reason
        )

    return witness


def _fallback(mission, where, stream, spec, scalar, direction, detection) -> tuple[str, str, str]:
    """A reading where the gyro does not decide: the declared parts, then the frame's hint."""
    if direction is None:
        direction = _frame_hint(stream.frame_ids, spec.frame)
        source = 'frame_id'
    else:
        source = 'declared'
    if scalar is None and detection.decided:
        scalar = detection.scalar
    if direction is None or scalar is None:
        missing = 'convention' if direction is None else 'scalar'
        raise MissionConfigError(
            mission.path, f'{where} {missing}',
            f'a declared {missing} ({" or ".join(DIRECTIONS) if missing == "convention" else "first or last"}): '
            f'the gyro cannot tell, {detection.reason}',
            f'{spec.convention!r}' if missing == 'convention' else repr(spec.scalar),
        )  # fmt: skip
    return scalar, direction, source


__all__ = [
    'StreamConvention',
    'Witness',
    'attitude_stream_names',
    'direction_witness',
    'read_attitude_stream',
]
