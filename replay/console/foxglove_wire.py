"""The Foxglove WebSocket protocol's frames, as ``marmotte serve`` speaks them.

Text frames are JSON objects with an ``op``; binary frames start with a one-byte opcode and
are little-endian. The layouts are those foxglove-sdk's own server sends and parses (the
tests compare ours with its bytes):

- server → client, binary: 1 message data (u32 subscription id, u64 log time ns, payload);
  2 time (u64 ns); 5 playback state (u8 status, u64 time ns, f32 speed, u8 did_seek,
  u32 length + request id, UTF-8);
- client → server, binary: 3 playback control request (u8 command 0 play / 1 pause,
  f32 speed, u8 has seek, u64 seek time ns, u32 length + request id);
- JSON: ``serverInfo``, ``advertise`` (a schema whose encoding is binary, protobuf or
  flatbuffer, is base64; text schemas are sent as text), ``status``; from the client
  ``subscribe`` and ``unsubscribe``.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass

#: The subprotocol names a client may ask for: the SDK's, then the protocol's former name.
SUBPROTOCOLS = ('foxglove.sdk.v1', 'foxglove.websocket.v1')

MESSAGE_DATA, TIME, PLAYBACK_CONTROL, PLAYBACK_STATE = 1, 2, 3, 5
PLAYING, PAUSED, BUFFERING, ENDED = 0, 1, 2, 3
PLAY, PAUSE = 0, 1
STATUS_INFO, STATUS_WARNING, STATUS_ERROR = 0, 1, 2

MESSAGE_HEADER = struct.Struct('<BIQ')
_TIME = struct.Struct('<BQ')
_STATE = struct.Struct('<BBQfBI')
_REQUEST = struct.Struct('<BfBQI')  # after the opcode
_BINARY_SCHEMAS = {'protobuf', 'flatbuffer'}


@dataclass(frozen=True)
class ChannelSpec:
    """A channel as advertised: topic, message encoding, schema name, encoding and bytes."""

    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: bytes


@dataclass(frozen=True)
class PlaybackRequest:
    """A client's playback control request.

    Attributes:
        play: Play (else pause).
        speed: Requested speed, × real time.
        seek_ns: Time to seek to, ns (None: no seek).
        request_id: The client's id, echoed in the state that answers it.
    """

    play: bool
    speed: float
    seek_ns: int | None
    request_id: str


@dataclass(frozen=True)
class PlaybackState:
    """The player's state: status (``PLAYING`` …), time ns, speed, did_seek, request id."""

    status: int
    time_ns: int
    speed: float
    did_seek: bool
    request_id: str = ''


def server_info(name: str, session_id: str, start_ns: int, end_ns: int) -> str:
    """The ``serverInfo`` JSON: time and playback control over ``[start_ns, end_ns]``."""
    return json.dumps({
        'op': 'serverInfo', 'name': name, 'capabilities': ['time', 'playbackControl'],
        'metadata': {'fg-library': 'marmotte'}, 'sessionId': session_id,
        'dataStartTime': _sec_nsec(start_ns), 'dataEndTime': _sec_nsec(end_ns),
    })  # fmt: skip


def _sec_nsec(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 10**9)
    return {'sec': sec, 'nsec': nsec}


def advertise(channels: list[ChannelSpec]) -> str:
    """The ``advertise`` JSON of every channel; channel ids are indexes + 1."""
    return json.dumps(
        {
            'op': 'advertise',
            'channels': [_advertised(i + 1, c) for i, c in enumerate(channels)],
        }
    )


def _advertised(channel_id: int, c: ChannelSpec) -> dict:
    if c.schema_encoding in _BINARY_SCHEMAS:
        schema = base64.b64encode(c.schema).decode('ascii')
    else:
        schema = c.schema.decode('utf-8', errors='replace')
    doc = {'id': channel_id, 'topic': c.topic, 'encoding': c.encoding, 'schemaName': c.schema_name}
    if c.schema_encoding:
        doc['schemaEncoding'] = c.schema_encoding
    doc['schema'] = schema
    return doc


def status(level: int, message: str) -> str:
    """A ``status`` JSON (0 info, 1 warning, 2 error)."""
    return json.dumps({'op': 'status', 'level': level, 'message': message})


def time_frame(t_ns: int) -> bytes:
    """The binary time frame."""
    return _TIME.pack(TIME, int(t_ns))


def playback_state_frame(state: PlaybackState) -> bytes:
    """The binary playback state frame."""
    rid = state.request_id.encode()
    return (
        _STATE.pack(
            PLAYBACK_STATE, state.status, int(state.time_ns), state.speed, state.did_seek, len(rid)
        )
        + rid
    )


def parse_playback_request(frame: bytes) -> PlaybackRequest:
    """A playback control request from its binary frame (opcode included).

    Raises:
        ValueError: The frame is shorter than its layout, its command or its request id is
            not one the protocol defines.
    """
    if len(frame) < 1 + _REQUEST.size:
        msg = f'playback request of {len(frame)} bytes, expected at least {1 + _REQUEST.size}'
        raise ValueError(msg)
    command, speed, has_seek, seek_ns, n = _REQUEST.unpack_from(frame, 1)
    if command not in (PLAY, PAUSE):
        msg = f'playback command {command}, expected 0 (play) or 1 (pause)'
        raise ValueError(msg)
    start = 1 + _REQUEST.size
    if len(frame) != start + n:
        msg = f'playback request id of {len(frame) - start} bytes, its length says {n}'
        raise ValueError(msg)
    try:
        rid = bytes(frame[start:]).decode()
    except UnicodeDecodeError as err:
        msg = f'playback request id is not UTF-8 ({err})'
        raise ValueError(msg) from None
    return PlaybackRequest(command == PLAY, float(speed), seek_ns if has_seek else None, rid)


__all__ = [
    'ENDED', 'MESSAGE_DATA', 'MESSAGE_HEADER', 'PAUSED', 'PLAYBACK_CONTROL', 'PLAYING',
    'STATUS_ERROR', 'SUBPROTOCOLS', 'ChannelSpec', 'PlaybackRequest', 'PlaybackState',
    'advertise', 'parse_playback_request', 'playback_state_frame', 'server_info', 'status',
    'time_frame',
]  # fmt: skip
