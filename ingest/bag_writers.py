"""ROS 1 and ROS 2 bag writing through rosbags (fixtures, simulated passes); outputs are atomic."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from rosbags.rosbag1 import Writer as Rosbag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer
from rosbags.typesys import Stores, get_typestore

from ingest.atomic import refuse_overwrite_input

#: One message to write: (topic, ROS 2 type name, log time in integer ns, CDR bytes).
Record = tuple[str, str, int, bytes]


def write_rosbag1(path: Path | str, records: Iterable[Record], *, store: object = None) -> Path:
    """Write a ROS 1 bag (messages converted from CDR) atomically.

    Args:
        path: The ``.bag`` file to create.
        records: Messages in any order; each topic keeps one type.
        store: A rosbags typestore that knows the types (the latest ROS 2 store by default).

    Returns:
        The path written.
    """
    ts = store or get_typestore(Stores.LATEST)
    # Connection definitions come from the ROS 1 store, whose std_msgs/Header has ``seq``, as
    # the converted bytes do (rosbags' CDR → ROS 1 conversion inserts seq = 0).
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    path = Path(path)
    tmpdir = Path(
        tempfile.mkdtemp(prefix='.bag-', dir=path.parent if path.parent.exists() else None)
    )
    tmp = tmpdir / path.name
    try:
        writer = Rosbag1Writer(tmp)
        writer.open()
        conns: dict[str, object] = {}
        for topic, msgtype, t_ns, data in records:
            if topic not in conns:
                conns[topic] = writer.add_connection(
                    topic, msgtype, typestore=ros1 if msgtype in ros1.fielddefs else ts
                )
            writer.write(conns[topic], t_ns, ts.cdr_to_ros1(data, msgtype))
        writer.close()
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.replace(path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path


def write_rosbag2(
    path: Path | str, records: Iterable[Record], *, store: object = None, storage: str = 'sqlite3'
) -> Path:
    """Write a ROS 2 bag directory (sqlite3 or mcap storage) atomically.

    Args:
        path: The bag directory to create (must not exist).
        records: Messages; each topic keeps one type.
        store: A rosbags typestore that knows the types.
        storage: ``sqlite3`` or ``mcap``.

    Returns:
        The directory written.

    Raises:
        FileExistsError: If ``path`` exists.
    """
    ts = store or get_typestore(Stores.LATEST)
    path = Path(path)
    if path.exists():
        msg = f'{path}: expected a new bag directory, found an existing path'
        raise FileExistsError(msg)
    refuse_overwrite_input(path, [])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f'.{path.name}-', dir=path.parent))
    bagdir = tmpdir / path.name
    try:
        kind = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        writer = Rosbag2Writer(bagdir, version=8, storage_plugin=kind)
        writer.open()
        conns: dict[str, object] = {}
        for topic, msgtype, t_ns, data in records:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            writer.write(conns[topic], t_ns, data)
        writer.close()
        bagdir.replace(path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path


__all__ = ['write_rosbag1', 'write_rosbag2']
