"""CCSDS space packets (CCSDS 133.0-B-2) found in a byte stream, damage and all.

A packet file is packets back to back: a 6-octet primary header (version 3 bits, type 1,
secondary-header flag 1, APID 11, sequence flags 2, sequence count 14, data length 16 — the
data field's octets minus one) then the data field. There is no sync marker, so a damaged
header would throw every later packet off; ``frame_packets`` therefore accepts a header only
where the packet it announces is followed by another plausible header (or by the end of the
file), and after damage searches forward, octet by octet, for the first header that starts
such a chain of two. A header is plausible when its version is 0, its packet fits in the file
and, for an APID whose layout fixes the length, the length is that one.

The walk is compiled (numba); ``frame_packets_reference`` is the same rule in plain Python,
kept for the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

PRIMARY_HEADER_OCTETS = 6
#: APIDs are 11 bits; 0x7FF is the idle (fill) packet's.
APID_COUNT = 2048
IDLE_APID = 0x7FF
SEQUENCE_MODULO = 1 << 14

#: Kinds of damaged region.
BAD_HEADER = 1  # no plausible packet starts here
TRUNCATED = 2  # the file ends inside a packet (or a header)


@dataclass(frozen=True)
class Framing:
    """Where the packets of a byte stream are, and what lies between them.

    Attributes:
        offsets: Start of each complete packet, int64 octets, in file order (P,).
        lengths: Each packet's total length, primary header included, int64 octets (P,).
        apid: Each packet's APID (P,).
        sequence: Each packet's sequence count, 0–16383 (P,).
        damage_start: Start of each skipped region, octets (D,).
        damage_end: End (exclusive) of each skipped region (D,).
        damage_kind: ``BAD_HEADER`` or ``TRUNCATED`` (D,).
    """

    offsets: NDArray[np.int64]
    lengths: NDArray[np.int64]
    apid: NDArray[np.int64]
    sequence: NDArray[np.int64]
    damage_start: NDArray[np.int64]
    damage_end: NDArray[np.int64]
    damage_kind: NDArray[np.int64]


@numba.njit(cache=True)
def _length_at(buf, o, n, fixed_length):  # pragma: no cover - compiled
    """Total length of the packet whose header starts at ``o``; 0 if implausible, -1 if cut."""
    if o + PRIMARY_HEADER_OCTETS > n:
        return -1
    if buf[o] >> 5 != 0:
        return 0
    apid = ((buf[o] & 7) << 8) | buf[o + 1]
    length = ((buf[o + 4] << 8) | buf[o + 5]) + PRIMARY_HEADER_OCTETS + 1
    if fixed_length[apid] > 0 and length != fixed_length[apid]:
        return 0
    if o + length > n:
        return -1
    return length


@numba.njit(cache=True)
def _chain_at(buf, p, n, fixed_length, trusted):  # pragma: no cover - compiled
    """Whether a trusted APID's packet starts at ``p`` and is followed by a header or the end."""
    length = _length_at(buf, p, n, fixed_length)
    if length <= 0:
        return False
    if not trusted[((buf[p] & 7) << 8) | buf[p + 1]]:
        return False
    nxt = p + length
    return nxt == n or _length_at(buf, nxt, n, fixed_length) > 0


@numba.njit(cache=True)
def _resync(buf, q, n, fixed_length, trusted):  # pragma: no cover - compiled
    for p in range(q, n - PRIMARY_HEADER_OCTETS + 1):
        if _chain_at(buf, p, n, fixed_length, trusted):
            return p
    return n


@numba.njit(cache=True)
def _frame(buf, fixed_length, trusted):  # pragma: no cover - compiled
    n = buf.shape[0]
    cap = n // (PRIMARY_HEADER_OCTETS + 1) + 1
    offsets = np.empty(cap, np.int64)
    lengths = np.empty(cap, np.int64)
    d_start = np.empty(cap, np.int64)
    d_end = np.empty(cap, np.int64)
    d_kind = np.empty(cap, np.int64)
    k = 0
    d = 0
    o = 0
    seen = trusted.copy()
    while o < n:
        length = _length_at(buf, o, n, fixed_length)
        if length > 0:
            nxt = o + length
            apid = ((buf[o] & 7) << 8) | buf[o + 1]
            follows = nxt == n or _length_at(buf, nxt, n, fixed_length) > 0
            if follows or fixed_length[apid] > 0:
                offsets[k] = o
                lengths[k] = length
                k += 1
                seen[apid] = True
                o = nxt
                continue
            # An unverified length followed by nothing plausible: it is either this packet's
            # length that is damaged (a chain restarts inside it) or what follows.
            p = _resync(buf, o + 1, n, fixed_length, seen)
            if p >= nxt:
                offsets[k] = o
                lengths[k] = length
                k += 1
                seen[apid] = True
                o = nxt
                if p > nxt:
                    d_start[d] = nxt
                    d_end[d] = p
                    d_kind[d] = TRUNCATED if p == n else BAD_HEADER
                    d += 1
                    o = p
                continue
        p = _resync(buf, o + 1, n, fixed_length, seen)
        d_start[d] = o
        d_end[d] = p
        d_kind[d] = TRUNCATED if (length < 0 and p == n) else BAD_HEADER
        d += 1
        o = p
    return offsets[:k], lengths[:k], d_start[:d], d_end[:d], d_kind[:d]


def _header_arrays(buf: NDArray[np.uint8], offsets: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
    b0 = buf[offsets].astype(np.int64)
    b1 = buf[offsets + 1].astype(np.int64)
    b2 = buf[offsets + 2].astype(np.int64)
    b3 = buf[offsets + 3].astype(np.int64)
    return ((b0 & 7) << 8) | b1, ((b2 & 0x3F) << 8) | b3


def _tables(
    fixed_length: dict[int, int] | None, trusted: set[int] | None
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    fixed = np.zeros(APID_COUNT, np.int64)
    for apid, length in (fixed_length or {}).items():
        fixed[int(apid)] = int(length)
    trust = np.zeros(APID_COUNT, np.bool_)
    for apid in trusted or ():
        trust[int(apid)] = True
    return fixed, trust


def frame_packets(
    buf: NDArray[np.uint8],
    fixed_length: dict[int, int] | None = None,
    trusted: set[int] | None = None,
) -> Framing:
    """Find the complete packets of ``buf`` and the regions that are not packets.

    Args:
        buf: The bytes, uint8 (a memory map is fine: it is read, never copied).
        fixed_length: Total length (header included, octets) of each APID whose layout fixes
            it; a header of that APID announcing another length is damage.
        trusted: APIDs a search after damage may restart on (the declared ones); APIDs met
            before the damage are trusted too.

    Returns:
        The packets' offsets, lengths, APIDs and sequence counts, and the skipped regions.
    """
    fixed, trust = _tables(fixed_length, trusted)
    offsets, lengths, d_start, d_end, d_kind = _frame(np.asarray(buf, np.uint8), fixed, trust)
    apid, seq = _header_arrays(buf, offsets)
    return Framing(offsets, lengths, apid, seq, d_start, d_end, d_kind)


def frame_packets_reference(
    data: bytes, fixed_length: dict[int, int] | None = None, trusted: set[int] | None = None
) -> tuple[list[tuple[int, int]], list[tuple[int, int, int]]]:
    """The rule of ``frame_packets`` in plain Python: (offset, length) pairs and damage runs."""
    n = len(data)
    fixed = dict(fixed_length or {})

    def length_at(o: int) -> int:
        if o + PRIMARY_HEADER_OCTETS > n:
            return -1
        if data[o] >> 5:
            return 0
        apid = ((data[o] & 7) << 8) | data[o + 1]
        length = int.from_bytes(data[o + 4 : o + 6], 'big') + PRIMARY_HEADER_OCTETS + 1
        if fixed.get(apid, length) != length:
            return 0
        return -1 if o + length > n else length

    def apid_at(o: int) -> int:
        return ((data[o] & 7) << 8) | data[o + 1]

    seen = set(trusted or ())

    def resync(q: int) -> int:
        for p in range(q, n - PRIMARY_HEADER_OCTETS + 1):
            length = length_at(p)
            chained = length > 0 and (p + length == n or length_at(p + length) > 0)
            if chained and apid_at(p) in seen:
                return p
        return n

    packets: list[tuple[int, int]] = []
    damage: list[tuple[int, int, int]] = []
    o = 0
    while o < n:
        length = length_at(o)
        if length > 0:
            nxt = o + length
            follows = nxt == n or length_at(nxt) > 0
            if follows or apid_at(o) in fixed:
                packets.append((o, length))
                seen.add(apid_at(o))
                o = nxt
                continue
            p = resync(o + 1)
            if p >= nxt:
                packets.append((o, length))
                seen.add(apid_at(o))
                if p > nxt:
                    damage.append((nxt, p, TRUNCATED if p == n else BAD_HEADER))
                o = p
                continue
        p = resync(o + 1)
        damage.append((o, p, TRUNCATED if (length < 0 and p == n) else BAD_HEADER))
        o = p
    return packets, damage


@dataclass(frozen=True)
class SequenceBreak:
    """Packets of one APID that did not follow one another by one sequence count.

    Attributes:
        apid: The APID.
        offset: Byte offset of the packet after the break.
        missing: Packets missing between the two (modulo 16384); 0 for a repeat.
        damaged: The packet's own count is off by itself (its neighbours follow one another
            by two): the count is damaged, no packet is missing.
    """

    apid: int
    offset: int
    missing: int
    damaged: bool = False


def sequence_breaks(framing: Framing) -> list[SequenceBreak]:
    """Every gap, repeat and damaged count of the sequence count, per APID (idle excluded)."""
    breaks: list[SequenceBreak] = []
    for apid in np.unique(framing.apid).tolist():
        if apid == IDLE_APID:
            continue
        rows = np.flatnonzero(framing.apid == apid)
        seq = framing.sequence[rows]
        step = (seq[1:] - seq[:-1]) % SEQUENCE_MODULO
        skip = set()
        for i in np.flatnonzero(step != 1).tolist():
            if i in skip:
                continue
            offset = int(framing.offsets[rows[i + 1]])
            lone = i + 2 < seq.shape[0] and (seq[i + 2] - seq[i]) % SEQUENCE_MODULO == 2
            if lone and step[i + 1] != 1:
                breaks.append(SequenceBreak(int(apid), offset, 0, damaged=True))
                skip.add(i + 1)
                continue
            breaks.append(SequenceBreak(int(apid), offset, int(step[i] - 1 if step[i] else 0)))
    breaks.sort(key=lambda b: b.offset)
    return breaks


__all__ = [
    'APID_COUNT',
    'BAD_HEADER',
    'IDLE_APID',
    'PRIMARY_HEADER_OCTETS',
    'TRUNCATED',
    'Framing',
    'SequenceBreak',
    'frame_packets',
    'frame_packets_reference',
    'sequence_breaks',
]
