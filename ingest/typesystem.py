"""Message definitions: embedded in the file, supplied by the user, and the missing-type error.

Definitions are parsed with ``rosbags.typesys`` into one ``Typestore`` per log. Type names are
normalized to the ROS 2 form ``pkg/msg/Name`` (a ROS 1 ``pkg/Name`` becomes ``pkg/msg/Name``).
Embedded definitions come in the concatenated form MCAP and ROS 1 use: the main definition,
then for every dependency a line of ``=`` signs, a ``MSG: pkg/Name`` line and its definition.
ROS 2 service-event channels embed only the ``.srv`` text; the event type is rebuilt from it
with the standard ``service_msgs/msg/ServiceEventInfo`` layout.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Container, Iterable
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError

from ingest.errors import FormatError, MissingTypeError
from ingest.raw_messages import ChannelInfo

_SEPARATOR = re.compile(r'^=+\s*$', re.MULTILINE)
_SERVICE_EVENT = re.compile(r'^(?P<pkg>[^/]+)/srv/(?P<name>\w+)_Event$')

_SERVICE_EVENT_INFO = """\
uint8 REQUEST_SENT = 0
uint8 REQUEST_RECEIVED = 1
uint8 RESPONSE_SENT = 2
uint8 RESPONSE_RECEIVED = 3
uint8 event_type
builtin_interfaces/Time stamp
char[16] client_gid
int64 sequence_number
"""


def normalize_msgtype(name: str) -> str:
    """Return a type name in the ``pkg/msg/Name`` form (``pkg/Name`` gets ``/msg/``)."""
    parts = name.strip().split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return name.strip()


def split_concatenated(text: str, main_name: str) -> list[tuple[str, str]]:
    """Split a concatenated ``.msg`` definition into (type name, definition) pairs.

    Args:
        text: The concatenated definition (main type first, then ``MSG:`` sections).
        main_name: The main type's name.

    Returns:
        The sections, main type first, names normalized.
    """
    sections = _SEPARATOR.split(text)
    out = [(normalize_msgtype(main_name), sections[0])]
    for section in sections[1:]:
        body = section.strip('\n')
        if not body.strip():
            continue
        first, _, rest = body.partition('\n')
        if first.startswith('MSG:') or first.startswith('IDL:'):
            out.append((normalize_msgtype(first[4:].strip()), rest))
    return out


@functools.cache
def _bundled_store():
    return get_typestore(Stores.LATEST)


def type_closure(fielddefs: dict, name: str, known: Container[str]) -> dict:
    """``name``'s definition and those of the types it uses, but the ``known`` ones."""
    types: dict = {}
    todo = [name]
    while todo:
        item = todo.pop()
        if item in types or item in known or item not in fielddefs:
            continue
        types[item] = fielddefs[item]
        for _, (kind, detail) in fielddefs[item][1]:
            if kind == Nodetype.NAME:
                todo.append(detail)
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and detail[0][0] == Nodetype.NAME:
                todo.append(detail[0][1])
    return types


class TypeRegistry:
    """Message types known for one log: embedded definitions first, then the user's files.

    Args:
        path: The log (named in errors).
        user_types: ``.msg``/``.idl`` files, or directories searched for them.

    Raises:
        FormatError: If a user file does not parse.
    """

    def __init__(self, path: Path | str, user_types: Iterable[Path | str] = ()) -> None:
        self.path = Path(path)
        self.store = get_typestore(Stores.EMPTY)
        self._failed: dict[str, str] = {}
        self._user: dict[str, object] = {}
        for item in user_types:
            self._load_user(Path(item))

    def _load_user(self, item: Path) -> None:
        files = (
            sorted(item.rglob('*.msg')) + sorted(item.rglob('*.idl')) if item.is_dir() else [item]
        )
        for file in files:
            text = file.read_text(encoding='utf-8')
            try:
                if file.suffix == '.idl':
                    types = get_types_from_idl(text)
                else:
                    pkg = file.parent.parent.name if file.parent.name == 'msg' else file.parent.name
                    types = get_types_from_msg(text, f'{pkg}/msg/{file.stem}')
            except (TypesysError, ValueError) as err:
                raise FormatError(file, None, 'a ROS message definition', str(err)) from err
            self._user.update(types)
        self._register(dict(self._user))

    def _register(self, types: dict) -> None:
        fresh = {k: v for k, v in types.items() if k not in self.store.fielddefs}
        if fresh:
            self.store.register(fresh)

    def msgtype(self, channel: ChannelInfo) -> str:
        """Register a channel's type (from its embedded definition) and return its normalized name.

        Args:
            channel: The channel.

        Returns:
            The type name under which the store knows the channel's messages.

        Raises:
            MissingTypeError: If neither the file nor the user's definitions define the type.
        """
        name = normalize_msgtype(channel.schema_name)
        # rosbags files service types under pkg/srv/msg/Name; follow its spelling.
        alias = (
            name.replace('/srv/', '/srv/msg/')
            if '/srv/' in name and '/srv/msg/' not in name
            else name
        )
        if alias in self.store.fielddefs:
            return alias
        if name in self.store.fielddefs:
            return name
        if name in self._failed:
            raise MissingTypeError(self.path, channel.topic, channel.schema_name)
        text = channel.schema_data.decode('utf-8', errors='replace') if channel.schema_data else ''
        if text.strip() or channel.schema_encoding in ('ros2msg', 'ros1msg', 'ros2idl'):
            try:
                types = self._parse(name, text, channel.schema_encoding)
                self._register(types)
            except (TypesysError, ValueError, KeyError) as err:
                self._failed[name] = str(err)
        if alias in self.store.fielddefs:
            return alias
        if name not in self.store.fielddefs:
            self._from_bundled(name)
        if name not in self.store.fielddefs:
            self._failed.setdefault(name, 'no definition')
            raise MissingTypeError(self.path, channel.topic, channel.schema_name)
        return name

    def _from_bundled(self, name: str) -> None:
        """Take a standard type from rosbags' bundled ROS 2 store (bags that embed nothing)."""
        types = type_closure(_bundled_store().fielddefs, name, self.store.fielddefs)
        if types:
            self._register(types)

    def _parse(self, name: str, text: str, encoding: str) -> dict:
        if encoding == 'ros2idl':
            return dict(get_types_from_idl(text))
        event = _SERVICE_EVENT.match(name)
        if event and '---' in text and 'MSG:' not in text:
            return self._service_event_types(event['pkg'], event['name'], text)
        types: dict = {}
        for sub_name, body in split_concatenated(text, name):
            if sub_name in types or sub_name in self.store.fielddefs:
                continue
            types.update(get_types_from_msg(body, sub_name))
        # Dependencies must be present before registration; missing ones raise a KeyError-like
        # TypesysError inside register, which the caller reports as the missing type.
        return types

    def _service_event_types(self, pkg: str, name: str, text: str) -> dict:
        request, _, response = text.partition('\n---')
        types: dict = {}
        types.update(get_types_from_msg(request, f'{pkg}/srv/{name}_Request'))
        types.update(get_types_from_msg(response.lstrip('-\n'), f'{pkg}/srv/{name}_Response'))
        if 'service_msgs/msg/ServiceEventInfo' not in self.store.fielddefs:
            types.update(
                get_types_from_msg(_SERVICE_EVENT_INFO, 'service_msgs/msg/ServiceEventInfo')
            )
        event = (
            'service_msgs/ServiceEventInfo info\n'
            f'{pkg}/srv/{name}_Request[<=1] request\n'
            f'{pkg}/srv/{name}_Response[<=1] response\n'
        )
        types.update(get_types_from_msg(event, f'{pkg}/srv/{name}_Event'))
        return types


__all__ = ['TypeRegistry', 'normalize_msgtype', 'split_concatenated', 'type_closure']
