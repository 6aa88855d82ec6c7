"""``replay.mcap``: the replay's results as a Foxglove-ready MCAP, written from columns.

The file is indexed, zstd-compressed, and every channel is protobuf-encoded with its
FileDescriptorSet embedded (Foxglove's messages with the schemas foxglove-sdk ships), so
Foxglove, Lichtblick, Rerun or ``mcap_protobuf`` decode it without any file of ours. Each
channel's messages are encoded for all epochs at once (``protobuf_rows``) and the file is laid
out from those columns (``mcap_columns``): 388,333 messages of a 90-minute pass in under a
second, where one SDK call per message cost 0.5 s before any encoding.

Frames (spacecraft-centred: every translation is zero, the root frame ``gcrf`` is the GCRF
axes carried by the spacecraft's centre of mass):

- ``/tf`` (``foxglove.FrameTransforms``), one message per filter step: ``gcrf`` →
  ``body`` (reconstructed, smoothed), ``gcrf`` → ``body_predicted`` (the mission's law) and,
  at the epochs of the onboard estimate, ``gcrf`` → ``body_onboard``. As Foxglove defines a
  transform, each rotation is the child frame's orientation in its parent, ``gcrf_from_body``
  (the conjugate of the ``body_from_gcrf`` quaternions the replay works with).
- ``/tf_static`` (``foxglove.FrameTransforms``), once at the first epoch: ``body`` → each
  sensor with a boresight (its +z along the boresight).
- ``/attitude/reconstructed``, ``/attitude/predicted``, ``/attitude/onboard``
  (``foxglove.PoseInFrame``, frame ``gcrf``): the same orientations as poses.

Our own channels (messages in package ``marmotte``, schemas embedded like Foxglove's):

- ``/residuals/<sensor>`` (``marmotte.SensorResidual``): the filter's innovation of each
  measurement, body axes, rad, its normalized innovation squared and the gating decision.
- ``/attitude/error/<reference>`` (``marmotte.AttitudeError``): the error rotation vector from
  a reference (prediction, truth, onboard) to the reconstruction, body axes, deg, with the
  smoother's 3σ.
- ``/gyro_bias`` (``marmotte.GyroBias``): the smoothed bias and its 3σ, rad/s.
- ``/plan/deviation`` (``marmotte.PlanDeviation``), with a plan: flown − planned relative
  state in the target's LVLH frame, m and m/s, and whether it is outside the terminal box.
- ``/three_setpoint`` (``marmotte.ThreeSetpoint``), with ``[reconstruct]``: each epoch's
  status, candidate count, the singular values σ1 ≥ σ2 ≥ σ3 of the setpoints' rows and their
  condition σ1/σ3 (``reconstruct.observability``: σ3 → 0 at a tangency or bifurcation), and
  the three residuals (rad, or rad/s for a rate).
- ``/events`` and ``/expected_outages`` (``foxglove.Log``): one message at each event's start
  (level from its severity; ``name`` is the event kind), and each geometric outage.
- ``/timeline`` (``foxglove.Log``), with a ``[prediction] timeline``: one message at each leg's
  and slew's planned start (``name`` is the leg or slew), with its planned span and how it
  flew (RMS and largest error, settling time, dated delay, peak rates).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ingest.atomic import atomic_output
from replay.analysis.replay_types import ReplayResult
from replay.outputs.mcap_columns import ChannelMessages, write_mcap_columns
from replay.outputs.protobuf_rows import encode_columns, timestamp_columns

# ---- our protobuf messages -----------------------------------------------------------------

_DOUBLE, _STRING, _MESSAGE = 1, 9, 11  # FieldDescriptorProto.Type values

_MESSAGES: dict[str, list[tuple[str, int]]] = {
    'SensorResidual': [
        ('timestamp', _MESSAGE),
        ('sensor', _STRING),
        ('x', _DOUBLE),
        ('y', _DOUBLE),
        ('z', _DOUBLE),
        ('nis', _DOUBLE),
        ('decision', _STRING),
    ],
    'AttitudeError': [
        ('timestamp', _MESSAGE),
        ('reference', _STRING),
        ('x_deg', _DOUBLE),
        ('y_deg', _DOUBLE),
        ('z_deg', _DOUBLE),
        ('angle_deg', _DOUBLE),
        ('sigma3_x_deg', _DOUBLE),
        ('sigma3_y_deg', _DOUBLE),
        ('sigma3_z_deg', _DOUBLE),
    ],
    'PlanDeviation': [
        ('timestamp', _MESSAGE),
        ('x', _DOUBLE),
        ('y', _DOUBLE),
        ('z', _DOUBLE),
        ('vx', _DOUBLE),
        ('vy', _DOUBLE),
        ('vz', _DOUBLE),
        ('outside_box', _DOUBLE),
    ],
    'ThreeSetpoint': [
        ('timestamp', _MESSAGE),
        ('status', _STRING),
        ('candidates', _DOUBLE),
        ('sigma_1', _DOUBLE),
        ('sigma_2', _DOUBLE),
        ('sigma_3', _DOUBLE),
        ('condition', _DOUBLE),
        ('residual_1', _DOUBLE),
        ('residual_2', _DOUBLE),
        ('residual_3', _DOUBLE),
    ],
    'GyroBias': [
        ('timestamp', _MESSAGE),
        ('x', _DOUBLE),
        ('y', _DOUBLE),
        ('z', _DOUBLE),
        ('sigma3_x', _DOUBLE),
        ('sigma3_y', _DOUBLE),
        ('sigma3_z', _DOUBLE),
    ],
}

DECISIONS = {0: 'accepted', 1: 'rejected_gate', 2: 'rejected_disturbed', 3: 'used_to_reinitialize'}


@cache
def _marmotte_proto() -> tuple[bytes, Any]:
    """The FileDescriptorSet of ``marmotte/replay.proto`` (with its Timestamp import) and its pool."""
    from google.protobuf import descriptor_pb2, descriptor_pool, timestamp_pb2

    fd = descriptor_pb2.FileDescriptorProto(
        name='marmotte/replay.proto',
        package='marmotte',
        syntax='proto3',
        dependency=['google/protobuf/timestamp.proto'],
    )
    for name, fields in _MESSAGES.items():
        msg = fd.message_type.add(name=name)
        for number, (fname, ftype) in enumerate(fields, start=1):
            f = msg.field.add(name=fname, number=number, type=ftype, label=1)
            if ftype == _MESSAGE:
                f.type_name = '.google.protobuf.Timestamp'
    ts_fd = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(ts_fd)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(ts_fd)
    pool.Add(fd)
    return descriptor_pb2.FileDescriptorSet(file=[ts_fd, fd]).SerializeToString(), pool


@cache
def _foxglove_schema(name: str) -> tuple[Any, Any]:
    """A Foxglove message's schema (as the SDK ships it) and its protobuf descriptor."""
    import foxglove.messages as messages
    from google.protobuf import descriptor_pb2, descriptor_pool

    schema = getattr(messages, name).get_schema()
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    return schema, pool.FindMessageTypeByName(schema.name)


@dataclass(frozen=True)
class _Channel:
    """A channel to write: its topic and its schema (name, encoding, data), protobuf-encoded."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes


def _channel(topic: str, name: str) -> _Channel:
    """A protobuf channel of ``marmotte.<name>`` or, for ``foxglove.<name>``, the SDK's schema."""
    if name.startswith('foxglove.'):
        schema = _foxglove_schema(name.removeprefix('foxglove.'))[0]
        return _Channel(topic, schema.name, schema.encoding, bytes(schema.data))
    data, _ = _marmotte_proto()
    return _Channel(topic, f'marmotte.{name}', 'protobuf', data)


def _records(name: str, t_ns: NDArray[np.int64], **columns: Any) -> tuple[NDArray, NDArray]:
    """One encoded ``marmotte.<name>`` message per epoch; columns are arrays or one string."""
    _, pool = _marmotte_proto()
    return encode_columns(
        pool.FindMessageTypeByName(f'marmotte.{name}'),
        {'timestamp': timestamp_columns(t_ns), **columns},
        len(t_ns),
    )


def _quaternion(q: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    return {axis: q[:, i] for i, axis in enumerate('xyzw')}


class _Queue:
    """Every channel's encoded messages, written at the end in one global log-time order.

    Readers that play a file (Foxglove, ``marmotte serve``) then never meet a chunk that goes
    back in time; the sort is stable, so messages of one epoch keep the order they came in.
    """

    def __init__(self) -> None:
        self.items: list[tuple[_Channel, ChannelMessages]] = []
        self.counts: dict[str, int] = {}

    def add(
        self, channel: _Channel, t_ns: NDArray[np.int64],
        messages: list[bytes] | tuple[NDArray[np.uint8], NDArray[np.int64]],
    ) -> None:  # fmt: skip
        """A channel's messages: one ``bytes`` each, or all at once with their end offsets."""
        t = np.asarray(t_ns, dtype=np.int64)
        if isinstance(messages, tuple):
            batch = ChannelMessages(0, t, messages[0], np.asarray(messages[1], np.int64))
        else:
            batch = ChannelMessages.from_list(0, t, messages)
        self.items.append((channel, batch))
        self.counts[channel.topic] = self.counts.get(channel.topic, 0) + len(t)

    def write(self, stream: Any, metadata: dict[str, str]) -> None:
        """The file (``mcap_columns``): one schema per name, a channel per topic with messages."""
        schemas: dict[str, tuple[int, str, str, bytes]] = {}
        channels, batches = [], []
        for cid, (ch, batch) in enumerate((i for i in self.items if len(i[1].log_time)), 1):
            if ch.schema_name not in schemas:
                schemas[ch.schema_name] = (
                    len(schemas) + 1, ch.schema_name, ch.schema_encoding, ch.schema_data
                )  # fmt: skip
            channels.append((cid, ch.topic, schemas[ch.schema_name][0], 'protobuf'))
            batches.append(replace(batch, channel_id=cid))
        write_mcap_columns(
            stream, list(schemas.values()), channels, batches,
            metadata=[('marmotte', metadata)], library='marmotte (mcap columns)',
        )  # fmt: skip


# Conjugation: ``gcrf_from_body`` (x, y, z, w) rows from ``body_from_gcrf`` ones.
_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def _boresight_rotation(boresight: NDArray[np.float64]) -> list[float]:
    """``body_from_sensor`` (x, y, z, w) taking the sensor's +z onto the boresight."""
    from scipy.spatial.transform import Rotation

    b = np.asarray(boresight, dtype=np.float64)
    b = b / np.linalg.norm(b)
    rot, _ = Rotation.align_vectors([b], [[0.0, 0.0, 1.0]])
    return rot.as_quat().tolist()


def _stamp(t_ns: int):
    """A ``foxglove.Timestamp`` of UTC int64 ns."""
    from foxglove.messages import Timestamp

    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def _add_frames(res: ReplayResult, queue: _Queue) -> None:
    """``/tf_static`` (sensor boresights), ``/attitude/*`` poses and ``/tf`` (body frames)."""
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

    t = res.fi.t_ns
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    # Static sensor frames, once at the first epoch.
    static = [
        FrameTransform(
            timestamp=_stamp(int(t[0])),
            parent_frame_id='body',
            child_frame_id=spec.name.strip('/').replace('/', '_'),
            translation=zero,
            rotation=Quaternion(
                **dict(zip('xyzw', _boresight_rotation(spec.boresight), strict=True))
            ),
        )
        for spec in res.inputs.sensors
        if spec.boresight is not None
    ]
    if static:
        channel = _channel('/tf_static', 'foxglove.FrameTransforms')
        queue.add(channel, t[:1], [FrameTransforms(transforms=static).encode()])

    # Body frames: reconstructed and predicted on the filter grid, onboard at its own epochs;
    # encoded for all epochs at once (replay.outputs.protobuf_rows), not one message object at a time.
    frames = [('body', 'reconstructed', t, res.smoothed.q * _CONJ)]
    if res.predicted_q is not None:
        frames.append(('body_predicted', 'predicted', t, res.predicted_q * _CONJ))
    onboard = (res.inputs.config.get('compare') or {}).get('onboard')
    if onboard and onboard in res.inputs.recorded:
        t_o, v_o = res.inputs.values(onboard)
        frames.append(('body_onboard', 'onboard', t_o, v_o[:, :4] * _CONJ))
    zero3 = {'x': 0.0, 'y': 0.0, 'z': 0.0}
    _, pose_type = _foxglove_schema('PoseInFrame')
    for _, label, ft, q in frames:
        topic = f'/attitude/{label}'
        pose = {'position': zero3, 'orientation': _quaternion(q)}
        rows = encode_columns(
            pose_type,
            {'timestamp': timestamp_columns(ft), 'frame_id': 'gcrf', 'pose': pose},
            len(ft),
        )
        queue.add(_channel(topic, 'foxglove.PoseInFrame'), ft, rows)
    # /tf: one FrameTransforms per epoch of any frame, holding the frames known then
    epochs = np.unique(np.concatenate([ft for _, _, ft, _ in frames]))
    elements = []
    for child, _, ft, q in frames:
        k = np.searchsorted(ft, epochs).clip(0, len(ft) - 1)
        present = ft[k] == epochs
        elements.append(
            (present, {
                'timestamp': timestamp_columns(epochs), 'parent_frame_id': 'gcrf',
                'child_frame_id': child, 'translation': zero3, 'rotation': _quaternion(q[k]),
            })
        )  # fmt: skip
    _, tf_type = _foxglove_schema('FrameTransforms')
    rows = encode_columns(tf_type, {'transforms': elements}, len(epochs))
    queue.add(_channel('/tf', 'foxglove.FrameTransforms'), epochs, rows)


def _add_series(res: ReplayResult, queue: _Queue) -> None:
    """Residuals, attitude errors, gyro bias and, with a plan, its deviation."""
    t = res.fi.t_ns
    # Residuals of every measurement the filter saw.
    rec = res.record
    for name, innovations in rec.innovations.items():
        seen = rec.decision[name] >= 0
        if not seen.any():
            continue
        topic = '/residuals/' + name.strip('/')
        v = innovations[seen]
        decision = np.array(list(DECISIONS.values()))[rec.decision[name][seen]]
        messages = _records(
            'SensorResidual', t[seen], sensor=name, x=v[:, 0], y=v[:, 1], z=v[:, 2],
            nis=rec.nis[name][seen], decision=decision,
        )  # fmt: skip
        queue.add(_channel(topic, 'SensorResidual'), t[seen], messages)

    for key, c in res.comparisons.items():
        topic = f'/attitude/error/{key}'
        e, s3 = np.degrees(c.error), np.degrees(3 * c.sigma)
        messages = _records(
            'AttitudeError', c.t_ns, reference=key, x_deg=e[:, 0], y_deg=e[:, 1], z_deg=e[:, 2],
            angle_deg=np.degrees(c.angle),
            sigma3_x_deg=s3[:, 0], sigma3_y_deg=s3[:, 1], sigma3_z_deg=s3[:, 2],
        )  # fmt: skip
        queue.add(_channel(topic, 'AttitudeError'), c.t_ns, messages)

    b, b3 = res.smoothed.bias, 3 * res.smoothed.bias_sigma
    messages = _records(
        'GyroBias', t, x=b[:, 0], y=b[:, 1], z=b[:, 2],
        sigma3_x=b3[:, 0], sigma3_y=b3[:, 1], sigma3_z=b3[:, 2],
    )  # fmt: skip
    queue.add(_channel('/gyro_bias', 'GyroBias'), t, messages)

    if res.setpoints is not None:
        _add_three_setpoint(res.setpoints.series, queue)

    if res.plan is not None:
        d, t_p = res.plan.deviation_lvlh, res.plan.t_utc_ns
        messages = _records(
            'PlanDeviation', t_p, x=d[:, 0], y=d[:, 1], z=d[:, 2], vx=d[:, 3], vy=d[:, 4],
            vz=d[:, 5], outside_box=res.plan.outside_box.astype(float),
        )  # fmt: skip
        queue.add(_channel('/plan/deviation', 'PlanDeviation'), t_p, messages)


def _add_three_setpoint(series: Any, queue: _Queue) -> None:
    """``/three_setpoint``: each epoch's status, candidates, observability and residuals."""
    from reconstruct.status import SolutionStatus

    n = len(series)
    sv = series.singular if series.singular is not None else np.full((n, 3), np.nan)
    names = np.array([s.name.lower() for s in SolutionStatus])[series.status]
    r = series.residuals
    messages = _records(
        'ThreeSetpoint', series.t_ns, status=names, candidates=series.candidates.astype(float),
        sigma_1=sv[:, 0], sigma_2=sv[:, 1], sigma_3=sv[:, 2], condition=series.condition,
        residual_1=r[:, 0], residual_2=r[:, 1], residual_3=r[:, 2],
    )  # fmt: skip
    queue.add(_channel('/three_setpoint', 'ThreeSetpoint'), series.t_ns, messages)


def _add_logs(res: ReplayResult, queue: _Queue) -> None:
    """``/events``, ``/expected_outages`` and, with a timeline, ``/timeline`` as logs."""
    from foxglove.messages import Log, LogLevel

    from replay.shared.events import Severity

    level = {
        Severity.INFO: LogLevel.Info,
        Severity.WARNING: LogLevel.Warning,
        Severity.ALARM: LogLevel.Error,
    }
    events = sorted(res.events, key=lambda e: e.start_ns)
    queue.add(
        _channel('/events', 'foxglove.Log'),
        np.array([e.start_ns for e in events], dtype=np.int64),
        [
            Log(timestamp=_stamp(e.start_ns), level=level[e.severity], message=e.message, name=e.kind, file=','.join(e.channels)).encode()
            for e in events
        ],
    )  # fmt: skip
    outages = sorted(res.expected_outages, key=lambda o: o['start_ns'])
    queue.add(
        _channel('/expected_outages', 'foxglove.Log'),
        np.array([o['start_ns'] for o in outages], dtype=np.int64),
        [
            Log(timestamp=_stamp(int(o['start_ns'])), level=LogLevel.Info, message=_outage_text(o), name=str(o['reason']), file=str(o['channel'])).encode()
            for o in outages
        ],
    )  # fmt: skip

    if res.legs:
        queue.add(
            _channel('/timeline', 'foxglove.Log'),
            np.array([g['start_ns'] for g in res.legs], dtype=np.int64),
            [
                Log(timestamp=_stamp(int(g['start_ns'])), level=LogLevel.Info, message=_leg_text(g), name=g['name'], file=g['kind']).encode()
                for g in res.legs
            ],
        )  # fmt: skip


def write_replay_mcap(res: ReplayResult, path: Path) -> dict[str, int]:
    """Write ``replay.mcap`` atomically; returns the message count per topic."""
    queue = _Queue()
    _add_frames(res, queue)
    _add_series(res, queue)
    _add_logs(res, queue)
    with atomic_output(path, 'wb') as handle:
        queue.write(
            handle,
            {
                'mission': res.inputs.mission.name,
                'pass': str(res.inputs.recorded.path),
                'frames': 'root gcrf, spacecraft-centred; each rotation is parent_from_child',
            },
        )
    return queue.counts


def _leg_text(leg: dict[str, Any]) -> str:
    """One leg or slew of the timeline as flown, in a sentence."""
    end = leg['end_ns']
    span = (
        'runs to the end' if end is None else f'planned for {(end - leg["start_ns"]) * 1e-9:.1f} s'
    )
    mode = f' in mode {leg["mode"]}' if leg.get('mode') else ''
    parts = [f'{leg["kind"]} {leg["name"]!r} starts (planned){mode}, {span}']
    if leg['rms_deg'] is not None:
        parts.append(f'error RMS {leg["rms_deg"]:.4f}°, max {leg["max_deg"]:.4f}°')
    for key, text in (
        ('settling_s', 'settled {:.1f} s after the slew'),
        ('delay_s', 'flown {:+.2f} s off the plan'),
        ('peak_rate_deg_s', 'peak rate {:.3f}°/s'),
        ('peak_accel_deg_s2', 'peak acceleration {:.4f}°/s²'),
    ):
        if leg.get(key) is not None:
            parts.append(text.format(leg[key]))
    return '; '.join(parts)


def _outage_text(outage: dict[str, Any]) -> str:
    return (
        f'{outage["channel"]}: expected outage ({outage["reason"]}), {outage["duration_s"]:.1f} s'
    )


__all__ = ['DECISIONS', 'write_replay_mcap']
