"""A file of CCSDS space packets read as a log: one channel per APID, indexed by the time code.

The file is memory-mapped and framed once (``ingest.ccsds_framing``); each APID becomes a
channel whose topic is its layout's name (``apid_<N>`` without one), whose messages are its
packets' bytes and whose log (and publish) time is the secondary header's time code in UTC
ns. Decoding goes through the layout carried in the channel's schema (``ingest.packet_decode``),
so a packet file takes the same path as any log: ``read_pass``, ``inspect``, ``export``,
mission files.

What is lost is reported as for the other formats, each with its byte offset: a region that
holds no packet (a damaged header), a file that ends inside a packet, a sequence-count gap
(the packets missing) per APID. Facts that lose nothing are notices: a sequence count that
repeats, idle packets, packets of an APID without a layout (framed, counted, not decoded),
packets without a secondary header (no time code: not indexed, not decoded).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ingest.ccsds_framing import (
    IDLE_APID,
    PRIMARY_HEADER_OCTETS,
    TRUNCATED,
    Framing,
    frame_packets,
    sequence_breaks,
)
from ingest.damage import Damage, Notice
from ingest.errors import FormatError, TruncatedError
from ingest.input_files import check_input_file
from ingest.log_reader import LogReader
from ingest.packet_layout import ApidLayout, PacketLayouts
from ingest.raw_messages import ChannelInfo, RawBatch, in_window

#: Packets per batch: bounds the memory one decoding step holds.
BATCH_PACKETS = 1 << 18
ENCODING = 'ccsds'
SCHEMA_ENCODING = 'marmotte-packet-layout'


def _packet_bytes(path: Path) -> tuple[NDArray[np.uint8], list[tuple[Path, int]]]:
    """The bytes to frame, and each file's start in them.

    A file is memory-mapped; a directory's regular files (hidden ones and layouts aside) are
    read in name order, back to back, as one stream: a packet cut at a file's end is damage.
    """
    if path.is_dir():
        files = sorted(
            p for p in path.iterdir()
            if p.is_file() and not p.name.startswith('.') and p.suffix not in ('.toml', '.csv')
        )  # fmt: skip
    else:
        files = [path]
    sizes = [p.stat().st_size for p in files]
    if not files or sum(sizes) == 0:
        raise FormatError(path, 0, 'CCSDS space packets', 'an empty file' if files else 'no file')
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64).tolist()
    if len(files) == 1:
        return np.memmap(files[0], dtype=np.uint8, mode='r'), [(files[0], 0)]
    data = np.concatenate([np.fromfile(p, dtype=np.uint8) for p in files])
    return data, list(zip(files, starts, strict=True))


class PacketReader(LogReader):
    """Read a CCSDS packet file with declared layouts.

    Args:
        path: The packet file, or a directory of them (read in name order).
        layouts: The APIDs' layouts and the time code.
        strict: Raise on the first damage instead of salvaging it.

    Raises:
        FormatError: If the file is empty or holds no packet at all.
    """

    format_name = 'ccsds'

    def __init__(self, path: Path | str, layouts: PacketLayouts, *, strict: bool = False) -> None:
        self.path = check_input_file(path, 'log', directory_ok=True)
        self.layouts = layouts
        self.strict = strict
        self.warnings: list[Damage | Notice] = []
        self._buf, self._files = _packet_bytes(self.path)
        fixed = {a: lay.fixed_length for a, lay in layouts.apids.items() if lay.fixed_length}
        self.framing = frame_packets(self._buf, fixed, set(layouts.apids))
        if self.framing.offsets.shape[0] == 0:
            raise FormatError(self.path, 0, 'a CCSDS space packet header', 'none in the file')
        self._report_damage()
        self._channels, self._rows, self._times = self._index_channels()

    # ----------------------------------------------------------------- damage
    def _where(self, offset: int) -> tuple[Path, int]:
        """The file and the byte in it of an offset into the packets read."""
        starts = [s for _, s in self._files]
        k = int(np.searchsorted(starts, offset, side='right')) - 1
        return self._files[k][0], offset - starts[k]

    def _damage(self, offset: int, what: str, lost: str) -> None:
        path, at = self._where(offset)
        if self.strict:
            raise TruncatedError(path, at, 'a complete CCSDS packet', what)
        self.warnings.append(Damage(path, at, what, lost))

    def _notice(self, offset: int, what: str) -> None:
        path, at = self._where(offset)
        self.warnings.append(Notice(path, f'byte {at}: {what}'))

    def _report_damage(self) -> None:
        fr = self.framing
        for start, end, kind in zip(
            fr.damage_start.tolist(), fr.damage_end.tolist(), fr.damage_kind.tolist(), strict=True
        ):
            what = (
                'the file ends inside a packet'
                if kind == TRUNCATED
                else 'no CCSDS packet header (damaged header or foreign bytes)'
            )
            self._damage(start, what, f'{end - start} bytes up to byte {self._where(end)[1]}')
        for brk in sequence_breaks(fr):
            if brk.missing:
                plural = 's' if brk.missing > 1 else ''
                self._damage(
                    brk.offset,
                    f'APID {brk.apid}: sequence count skips {brk.missing}',
                    f'{brk.missing} packet{plural} before it',
                )
            else:
                what = (
                    'sequence count damaged (its neighbours follow)'
                    if brk.damaged
                    else 'sequence count repeats'
                )
                self._notice(brk.offset, f'APID {brk.apid}: {what}')

    # ----------------------------------------------------------------- channels
    def _index_channels(
        self,
    ) -> tuple[dict[int, ChannelInfo], dict[int, NDArray], dict[int, NDArray]]:
        fr = self.framing
        secondary = (self._buf[fr.offsets] >> 3) & 1
        channels: dict[int, ChannelInfo] = {}
        rows: dict[int, NDArray[np.int64]] = {}
        times: dict[int, NDArray[np.int64]] = {}
        for apid in np.unique(fr.apid).tolist():
            mine = np.flatnonzero(fr.apid == apid)
            if apid == IDLE_APID:
                self.warnings.append(Notice(self.path, f'{mine.size} idle packets (APID 2047)'))
                continue
            layout = self.layouts.for_apid(apid)
            if layout is None:
                self._notice(
                    int(fr.offsets[mine[0]]),
                    f'APID {apid}: {mine.size} packets from here, no layout declared: counted, '
                    'not decoded',
                )
                continue
            no_time = mine[secondary[mine] == 0]
            if no_time.size:
                self._notice(
                    int(fr.offsets[no_time[0]]),
                    f'APID {apid}: {no_time.size} packets without a secondary header from here: '
                    'no time code, not read',
                )
                mine = mine[secondary[mine] == 1]
            if mine.size == 0:
                continue
            short = (
                fr.lengths[mine]
                < PRIMARY_HEADER_OCTETS + self.layouts.time.offset + self.layouts.time.octets
            )
            if bool(short.any()):
                first = int(fr.offsets[mine[short][0]])
                self._damage(
                    first,
                    f'APID {apid}: packets too short for the time code',
                    f'{int(short.sum())} packets',
                )
                mine = mine[~short]
            t = self.layouts.time.utc_ns(
                self._buf, fr.offsets[mine] + PRIMARY_HEADER_OCTETS + self.layouts.time.offset
            )
            channels[apid] = self._channel(layout)
            rows[apid] = mine
            times[apid] = t
        return channels, rows, times

    def _channel(self, layout: ApidLayout) -> ChannelInfo:
        return ChannelInfo(
            id=layout.apid,
            topic=layout.name,
            encoding=ENCODING,
            schema_name=f'ccsds/apid/{layout.apid}',
            schema_encoding=SCHEMA_ENCODING,
            schema_data=layout.to_json(self.layouts.time),
            metadata={'apid': str(layout.apid)},
        )

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """One channel per APID that has a layout, keyed by APID."""
        return dict(self._channels)

    def close(self) -> None:
        """Release the memory map."""
        mm = getattr(self._buf, '_mmap', None)
        self._buf = np.zeros(0, np.uint8)
        if mm is not None:
            mm.close()

    def iter_batches(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawBatch]:
        """Yield each APID's packets in batches of at most ``BATCH_PACKETS``, in file order."""
        wanted = None if topics is None else set(topics)
        fr: Framing = self.framing
        for apid, channel in self._channels.items():
            if wanted is not None and channel.topic not in wanted:
                continue
            rows, t = self._rows[apid], self._times[apid]
            keep = in_window(t, start_ns, stop_ns)
            rows, t = rows[keep], t[keep]
            for i in range(0, rows.shape[0], BATCH_PACKETS):
                r = rows[i : i + BATCH_PACKETS]
                yield RawBatch(
                    channel, t[i : i + BATCH_PACKETS], t[i : i + BATCH_PACKETS], fr.sequence[r],
                    self._buf, fr.offsets[r], fr.lengths[r],
                )  # fmt: skip


__all__ = ['ENCODING', 'SCHEMA_ENCODING', 'PacketReader']
