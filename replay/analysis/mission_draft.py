"""``marmotte draft-mission``: a complete mission file from a log alone.

Steps (each a function):

1. ``channel_roles``: each channel's role from its message type, topic and frame: a gyro
   (``sensor_msgs/Imu``), a magnetometer (``MagneticField``), a sun sensor or another
   direction (``Vector3Stamped``), an attitude (``QuaternionStamped``, ``PoseStamped``, four
   numbers in a ``Float64MultiArray``), a position/velocity (``nav_msgs/Odometry``). Its
   units come from the type.
2. ``orbit_frame``: whether a position/velocity stream is GCRF or ITRF, from the data: in
   ITRF the orbit normal r × v turns at the Earth's rate, in GCRF it holds (J2 turns it
   10⁻³ times slower); the ``header.frame_id`` is the hint when the pass is too short.
3. A first mission with ``convention = "auto"`` everywhere is read as a replay reads it:
   each attitude stream's reading is decided from the gyro (``attitude_streams``).
4. ``sensor_noise`` estimates each sensor's σ; ``guess_prediction`` the law the attitude
   follows (the local orbital frames, or inertial), with its constant offset.
5. ``render``: the TOML text, a comment above every key saying what it means (from
   ``mission_schema``) and where the value came from.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ingest.errors import MissionConfigError
from ingest.inspection import inspect_log
from ingest.log_layout import Layout, read_layout
from ingest.mission import load_mission, mission_layouts, read_mission_pass
from ingest.read import read_pass
from ingest.static_transforms import read_static_transforms
from replay.analysis.draft_estimates import estimate_and_render
from replay.analysis.draft_toml import Draft, dump_toml
from replay.analysis.mission_orbit import mission_orbit
from replay.analysis.mission_tables import sensor_specs
from replay.analysis.named_roles import direction_of, pairing_tolerance_s, read_numbers, role_of
from replay.analysis.pass_events import event_settings
from replay.analysis.replay_types import ReplayInputs
from replay.analysis.sensor_frames import BODY_FRAMES
from sensors.earth_rotation import EARTH_ROTATION_RATE

_ITRF_NAMES = {'ecef', 'itrf', 'earth', 'wgs84', 'ecef_frame', 'itrf2020', 'itrf2014'}
_GCRF_NAMES = {'gcrf', 'eci', 'j2000', 'eme2000', 'icrf', 'inertial'}


@dataclass
class Channel:
    """A channel of the log given a role.

    Attributes:
        name: Its ``[streams.NAME]``.
        topic, msgtype: Where it comes from.
        role: ``gyro``, ``magnetometer``, ``sun``, ``attitude``, ``orbit``.
        fields: The fields read.
        unit: The recorded unit (None: SI or unit-less).
        time_basis: ``header`` when the message has a header, else ``log``.
        why: Where the role came from (the comment above the stream).
    """

    name: str
    topic: str
    msgtype: str
    role: str
    fields: list[str]
    unit: str | None
    time_basis: str
    why: str
    frame_ids: tuple[str, ...] = ()
    frame: str | None = None
    notes: dict[str, Any] = field(default_factory=dict)


def _short(msgtype: str) -> str:
    return msgtype.replace('/msg/', '/')


def _role(topic: str, msgtype: str) -> tuple[str, list[str], str | None, str] | None:
    """(role, fields, unit, why) of a channel, or None for one the replay does not use."""
    t, name = _short(msgtype), topic.lower()
    if t == 'sensor_msgs/Imu':
        return 'gyro', ['angular_velocity'], 'rad/s', f'{t}: body rates, rad/s by the type'
    if t == 'sensor_msgs/MagneticField':
        return 'magnetometer', ['magnetic_field'], 'T', f'{t}: tesla by the type'
    if t in ('geometry_msgs/QuaternionStamped', 'geometry_msgs/PoseStamped'):
        fld = 'quaternion' if t.endswith('QuaternionStamped') else 'pose.orientation'
        return 'attitude', [fld], None, f'{t}: an orientation'
    if t == 'std_msgs/Float64MultiArray':
        return 'attitude', ['data'], None, f'{t}: four numbers, read as a quaternion'
    if t == 'nav_msgs/Odometry':
        return (
            'orbit',
            ['pose.pose.position', 'twist.twist.linear'],
            'm',
            (f'{t}: position (m) and velocity (m/s)'),
        )
    if t == 'geometry_msgs/Vector3Stamped' and 'sun' in name:
        return 'sun', ['vector'], None, f'{t} on a topic naming the Sun: a direction to it'
    if t == 'geometry_msgs/Vector3Stamped' and 'mag' in name:
        return 'magnetometer', ['vector'], 'T', f'{t} on a topic naming the field (unit checked)'
    return None


_NAMES = {'gyro': 'gyro', 'magnetometer': 'magnetometer', 'sun': 'sun_sensor', 'orbit': 'gnss'}


def channel_roles(log: Path, layouts: Layout | None = None) -> list[Channel]:
    """The channels the replay can use, named and given a role (module step 1)."""
    report = inspect_log(log, layouts)
    if report.format in ('ccsds', 'table'):
        return named_channels(log, layouts)
    out: list[Channel] = []
    taken: set[str] = set()
    for c in report.channels:
        role = _role(c.topic, c.schema)
        if role is None:
            continue
        kind, fields, unit, why = role
        base = _NAMES.get(kind) or _attitude_name(c.topic)
        name, k = base, 2
        while name in taken:
            name, k = f'{base}_{k}', k + 1
        taken.add(name)
        basis = 'log' if _short(c.schema) == 'std_msgs/Float64MultiArray' else 'header'
        out.append(Channel(name, c.topic, c.schema, kind, fields, unit, basis, why))
    _read_frames_and_values(log, out)
    _sensor_frames(log, out)
    return out


def named_channels(log: Path, layouts: Layout | None) -> list[Channel]:
    """Module step 1 for packets and tables: roles from names, checked on the data."""
    p, found = read_numbers(log, layouts)
    out: list[Channel] = []
    taken: set[str] = set()
    for g in found:
        role = role_of(g)
        topics = [m.topic for m in g.members]
        if role is None or (p.format != 'table' and len(set(topics)) > 1):
            continue
        base = _NAMES.get(role) or _attitude_name(g.stem)
        name, k = base, 2
        while name in taken:
            name, k = f'{base}_{k}', k + 1
        taken.add(name)
        fields = ['value'] if p.format == 'table' else [m.field for m in g.members]
        units = {m.unit for m in g.members}
        unit = units.pop() if len(units) == 1 else None
        why = f'{", ".join(m.label for m in g.members)}: a {g.kind} named {g.stem!r}'
        if role == 'magnetometer' and unit is None:
            values = np.column_stack([m.values.reshape(m.values.shape[0], -1) for m in g.members])
            unit = _field_unit(float(np.nanmedian(np.linalg.norm(values[:, :3], axis=1))))
            why += f', {unit} by its field norm'
        elif role == 'gyro' and unit is None:
            unit, why = 'rad/s', why + ', rad/s assumed (the log gives no unit: check it)'
        elif unit is not None:
            why += f', {unit} by the log'
        c = Channel(name, topics[0], g.stem, role, fields, unit, 'header', why)
        if g.scalar is not None:
            c.notes['scalar'] = g.scalar
            c.why += f', scalar {g.scalar} by its names'
        direction = direction_of(g) if g.kind == 'quaternion' else None
        if direction is not None:
            c.notes['convention'] = direction
            c.why += f', {direction} by its name'
        if p.format == 'table':
            c.notes['topics'] = topics
            tol = pairing_tolerance_s(g)
            if tol > 0:
                c.notes['pair_within_s'] = float(f'{tol:.3g}')
        out.append(c)
    return out


_TRACKER_HINTS = ('st', 'star', 'tracker', 'stt', 'str')


def _sensor_frames(log: Path, channels: list[Channel]) -> None:
    """An attitude stream of a sensor frame: the ``/tf_static`` frame no other stream claims.

    A ``QuaternionStamped`` names only its reference (``gcrf``); the sensor frame whose
    attitude it gives is found among the tree's frames that no channel's header names: the
    one whose name reads like a star tracker's, or the only one.
    """
    tree = read_static_transforms(log)
    if not tree:
        return
    claimed = {f.lstrip('/') for c in channels for f in c.frame_ids}
    free = sorted(tree.frames - claimed - BODY_FRAMES)
    for c in channels:
        if c.role != 'attitude' or not c.name.startswith('star'):
            continue
        named = [f for f in free if any(h in f.lower() for h in _TRACKER_HINTS)]
        pick = named[0] if len(named) == 1 else free[0] if len(free) == 1 else None
        if pick is not None:
            c.frame = pick
            c.why += f'; the attitude of {pick!r}, the /tf_static frame no other stream names'


def _attitude_name(topic: str) -> str:
    t = topic.lower()
    if any(w in t for w in ('star', 'tracker', 'stt', 'str')):
        return 'star_tracker'
    if 'truth' in t:
        return 'truth'
    return 'onboard'


def _read_frames_and_values(log: Path, channels: list[Channel]) -> None:
    """Each channel's frame ids and a look at its values (a field's size, a unit's scale)."""
    topics = [c.topic for c in channels]
    raw = read_pass(log, topics, {c.topic: c.fields for c in channels})
    for c in channels:
        s = raw.streams.get(c.topic)
        if s is None:
            continue
        c.frame_ids = s.frame_ids
        cols = [np.asarray(v, dtype=float) for v in s.columns.values()]
        values = np.column_stack([v.reshape(len(s), -1) for v in cols]) if cols else None
        c.notes['columns'] = 0 if values is None else values.shape[1]
        if c.role == 'magnetometer' and values is not None and c.fields == ['vector']:
            c.unit = _field_unit(float(np.nanmedian(np.linalg.norm(values[:, :3], axis=1))))


def _field_unit(norm: float) -> str:
    """The unit a magnetic field's median norm is in (LEO: 20–60 µT)."""
    for unit, scale in (('T', 1.0), ('uT', 1e-6), ('nT', 1e-9), ('G', 1e-4), ('mG', 1e-7)):
        if 5e-6 <= norm * scale <= 1e-4:
            return unit
    return 'T'


def orbit_frame(
    t_ns: np.ndarray, values: np.ndarray, frame_ids: tuple[str, ...]
) -> tuple[str, str]:
    """(``gcrf`` or ``itrf``, why) for a position/velocity stream (module step 2)."""
    ok = np.all(np.isfinite(values[:, :6]), axis=1)
    t, v = t_ns[ok], values[ok]
    hint = next((f for f in frame_ids if f.lower() in _ITRF_NAMES | _GCRF_NAMES), None)
    hint_frame = None if hint is None else ('itrf' if hint.lower() in _ITRF_NAMES else 'gcrf')
    if t.size >= 2 and (t[-1] - t[0]) * 1e-9 >= 60.0:
        h = np.cross(v[:, :3], v[:, 3:6])
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        span = (t[-1] - t[0]) * 1e-9
        rate = float(np.arccos(np.clip(h[0] @ h[-1], -1, 1))) / span
        # the normal's turn against the Earth's about the pole: sin(i)·ω⊕ (i the inclination)
        expected = EARTH_ROTATION_RATE * np.sqrt(max(1 - h[0][2] ** 2, 0.0))
        if expected > 1e-6:
            frame = 'itrf' if rate > 0.5 * expected else 'gcrf'
            why = (
                f'the orbit normal r × v turns at {rate:.3g} rad/s in the frame given, '
                f'the Earth would turn it at {expected:.3g}: {frame.upper()}'
            )
            if hint_frame and hint_frame != frame:
                why += f' (header.frame_id {hint!r} says otherwise: check it)'
            return frame, why
    if hint_frame:
        return hint_frame, f'header.frame_id {hint!r} (the pass is too short, or polar, to tell)'
    return 'gcrf', 'nothing tells (a short pass, no frame_id): GCRF assumed, check it'


def first_mission(
    channels: list[Channel], orbit: dict[str, Any] | None, layout: Path | None = None
) -> dict[str, Any]:
    """A mission document with every attitude stream on ``auto`` (module step 3)."""
    doc: dict[str, Any] = {'mission': {'time_basis': 'header'}, 'streams': {}}
    if layout is not None:
        doc['log'] = {'layout': str(Path(layout).resolve())}
    for c in channels:
        s: dict[str, Any] = {'topic': c.notes.get('topics', c.topic)}
        s['field'] = c.fields[0] if len(c.fields) == 1 else c.fields
        if 'pair_within_s' in c.notes:
            s['pair_within_s'] = c.notes['pair_within_s']
        if 'scalar' in c.notes:
            s['scalar'] = c.notes['scalar']
        if 'convention' in c.notes:
            s['convention'] = c.notes['convention']
        if c.unit:
            s['unit'] = c.unit
        if c.frame:
            s['frame'] = c.frame
        if c.time_basis != 'header':
            s['time_basis'] = c.time_basis
        doc['streams'][c.name] = s
    gyro = next(c for c in channels if c.role == 'gyro')
    sensors: dict[str, Any] = {}
    for c in channels:
        if c.role == 'sun' and orbit:
            sensors[c.name] = {'kind': 'vector', 'target': 'sun', 'sigma': 0.01, 'eclipses': True}
        elif c.role == 'magnetometer' and orbit:
            sensors[c.name] = {'kind': 'vector', 'target': 'magnetic_field', 'sigma': 0.05}
    quats = [c for c in channels if c.role == 'attitude']
    tracker = next((c for c in quats if c.name.startswith('star')), quats[0] if quats else None)
    if tracker is not None:
        sensors[tracker.name] = {'kind': 'quaternion', 'sigma': 1e-4}
    doc['filter'] = {'gyro': gyro.name, 'sensors': sensors}
    others = [c for c in quats if c is not tracker]
    compare = {}
    for c in others:
        key = 'truth' if c.name.startswith('truth') else 'onboard'
        compare.setdefault(key, c.name)
    if compare:
        doc['compare'] = compare
    if orbit:
        doc['orbit'] = orbit
    return doc


def _load_first(log: Path, doc: dict[str, Any], workdir: Path) -> ReplayInputs:
    """The first mission read as a replay reads it: streams in SI, conventions decided."""
    from replay.analysis.pass_replay import mount_vector_streams, read_attitude_streams

    path = workdir / 'first-draft.toml'
    path.write_text(dump_toml(doc), encoding='utf-8')
    mission = load_mission(path)
    gyro, sensors, settings = sensor_specs(mission)
    recorded = read_mission_pass(log, mission, optional=set(mission.streams) - {gyro})
    orbit = mission_orbit(mission, recorded, recorded[gyro].t_ns) if 'orbit' in doc else None
    sensors = tuple(s for s in sensors if s.name in recorded)
    inputs = ReplayInputs(
        mission, recorded, orbit, gyro, sensors, settings, mission.raw, event_settings(mission)
    )  # type: ignore[arg-type]
    tree = read_static_transforms(log, mission_layouts(mission))
    mount_vector_streams(inputs, tree)
    read_attitude_streams(inputs, tree)
    return inputs


def _read_as_drafted(log: Path, purpose: str, layout: Path | None = None):
    """Module steps 1–3: roles, the orbit, and the first mission read as a replay reads it.

    Returns (channels, first mission, replay inputs, why the orbit frame).
    """
    layouts = read_layout(layout) if layout is not None else None
    channels = channel_roles(log, layouts)
    if not any(c.role == 'gyro' for c in channels):
        want = 'a gyro (sensor_msgs/Imu, or numbers named GYRO_X, _Y, _Z)'
        raise MissionConfigError(log, 'channels', f'{want} {purpose}', 'none in the log')
    orbit, orbit_why = _orbit_table(log, channels, layouts)
    doc = first_mission(channels, orbit, layout)
    with tempfile.TemporaryDirectory(prefix='marmotte-draft-') as tmp:
        try:
            inputs = _load_first(log, doc, Path(tmp))
        except MissionConfigError as err:
            if err.path.parent != Path(tmp):
                raise
            # the first draft is a temporary file the user never sees: name the log instead
            key = f'the draft mission key {err.key}'
            raise MissionConfigError(log, key, err.expected, err.found) from None
    return channels, doc, inputs, orbit_why


def draft_mission(log: Path | str, layout: Path | str | None = None) -> Draft:
    """The mission file for ``log`` (module steps 1–5); ``layout`` for packets or a table."""
    log = Path(log)
    layout = None if layout is None else Path(layout)
    channels, doc, inputs, orbit_why = _read_as_drafted(log, 'for the filter', layout)
    return estimate_and_render(log, channels, doc, inputs, orbit_why, [])


def log_conventions(
    log: Path | str, layout: Path | str | None = None
) -> list[tuple[str, str, Any]]:
    """(topic, stream name, ``StreamConvention``) of every attitude stream of a log.

    From the log alone (``marmotte inspect --conventions``), as ``draft-mission`` decides.
    """
    layout = None if layout is None else Path(layout)
    channels, _, inputs, _ = _read_as_drafted(Path(log), 'to read attitudes against', layout)
    topics = {c.name: c.topic for c in channels}
    return [(topics[n], n, conv) for n, conv in inputs.conventions.items()]


def _orbit_table(
    log: Path, channels: list[Channel], layouts: Layout | None = None
) -> tuple[dict[str, Any] | None, str]:
    """``[orbit] stream`` from the first position/velocity channel, its frame decided."""
    gnss = next((c for c in channels if c.role == 'orbit'), None)
    if gnss is None:
        return None, 'the log has no position/velocity stream'
    fields = {gnss.topic: gnss.fields}
    raw = read_pass(log, [gnss.topic], fields, layouts=layouts).streams[gnss.topic]
    cols = [np.asarray(v, dtype=float) for v in raw.columns.values()]
    values = np.column_stack(cols)
    order = np.argsort(raw.t_ns)
    frame, why = orbit_frame(raw.t_ns[order], values[order], gnss.frame_ids)
    return {'stream': gnss.name, 'frame': frame}, why


__all__ = [
    'Channel',
    'channel_roles',
    'draft_mission',
    'first_mission',
    'log_conventions',
    'orbit_frame',
]
