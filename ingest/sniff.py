"""Identify a log's format from its magic bytes or directory layout, and open the right reader."""

from __future__ import annotations

from pathlib import Path

from ingest.errors import FormatError
from ingest.input_files import check_input_file
from ingest.log_layout import Layout
from ingest.log_reader import LogReader
from ingest.mcap_reader import McapReader
from ingest.packet_layout import PacketLayouts
from ingest.packet_reader import PacketReader
from ingest.rosbag1_reader import MAGIC as ROSBAG1_MAGIC
from ingest.rosbag1_reader import Rosbag1Reader
from ingest.rosbag2_reader import SQLITE_MAGIC, Rosbag2Reader
from ingest.table_layout import PARQUET_MAGIC, TableLayout

MCAP_MAGIC = b'\x89MCAP0\r\n'


def sniff_format(path: Path | str) -> str:
    """Return ``mcap``, ``rosbag1`` or ``rosbag2`` for a file or bag directory.

    Raises:
        FileNotFoundError: If the path does not exist.
        FormatError: If the file is empty or in none of the three formats.
    """
    path = Path(path)
    if path.is_dir():
        if (path / 'metadata.yaml').exists() or any(path.glob('*.db3')) or any(path.glob('*.mcap')):
            return 'rosbag2'
        raise FormatError(
            path, None, 'a ROS 2 bag directory (metadata.yaml, .db3 or .mcap files)', 'none of them'
        )
    check_input_file(path, 'log')  # not a device or a pipe: those would never end
    with path.open('rb') as f:
        head = f.read(16)
    if not head:
        raise FormatError(
            path, 0, 'an MCAP file, a ROS 1 bag or a ROS 2 storage file', 'an empty file'
        )
    if head.startswith(MCAP_MAGIC):
        return 'mcap'
    if head.startswith(ROSBAG1_MAGIC):
        return 'rosbag1'
    if head.startswith(SQLITE_MAGIC):
        return 'rosbag2'
    if ROSBAG1_MAGIC.startswith(head) or MCAP_MAGIC.startswith(head):
        raise FormatError(path, 0, 'a complete file header', f'only {len(head)} bytes')
    found = head.hex(' ')
    if head[0] >> 5 == 0:  # a CCSDS version-1 primary header could start so
        found += ' (CCSDS space packets? give their layout with --layout)'
    raise FormatError(path, 0, 'the magic of MCAP, ROS 1 bag or SQLite', found)


def open_log(path: Path | str, *, strict: bool = False, layouts: Layout | None = None) -> LogReader:
    """Open a log with the reader its format needs.

    A bare ``.mcap`` file is read as MCAP; a directory or ``.db3`` file as a ROS 2 bag; a
    Parquet file or a ``.csv`` file as a parameter table (its layout detected unless given);
    with packet layouts, a file that is none of these as CCSDS space packets.

    Args:
        path: A file or a ROS 2 bag directory.
        strict: Raise on the first damage instead of salvaging.
        layouts: The layout (``ingest.log_layout.read_layout``) of a packet file or a table.

    Returns:
        The reader (a context manager).

    Raises:
        FormatError: If the format is not recognised.
    """
    if Path(path).is_dir() and isinstance(layouts, PacketLayouts):
        return PacketReader(path, layouts, strict=strict)
    if not Path(path).is_dir():
        check_input_file(path, 'log')
        with Path(path).open('rb') as f:
            head = f.read(16)
        table = head.startswith(PARQUET_MAGIC) or Path(path).suffix.lower() == '.csv'
        if table or isinstance(layouts, TableLayout):
            if isinstance(layouts, PacketLayouts):
                raise FormatError(path, 0, 'packets for a packet layout', 'a parameter table')
            from ingest.parameter_table import TableReader  # pyarrow: only for a table

            return TableReader(path, layouts or TableLayout(), strict=strict)
        if isinstance(layouts, PacketLayouts) and not head.startswith(
            (MCAP_MAGIC, ROSBAG1_MAGIC, SQLITE_MAGIC)
        ):
            return PacketReader(path, layouts, strict=strict)
    fmt = sniff_format(path)
    if fmt == 'mcap':
        return McapReader(path, strict=strict)
    if fmt == 'rosbag1':
        return Rosbag1Reader(path, strict=strict)
    return Rosbag2Reader(path, strict=strict)
