"""CCSDS space packets laid out by hand from CCSDS 133.0-B-2 and 301.0-B-4, for the tests.

Written apart from ``ingest``: struct packing of the primary header's bit fields, a CUC time
code from a TAI−UTC that the caller states (IERS Bulletin C: 37 s since 2017-01-01), values
packed big-endian. Nothing here calls marmotte.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

#: 1958-01-01T00:00:00 (the CCSDS epoch) to 1970-01-01T00:00:00, in days: 12 years, 3 leap days.
DAYS_1958_TO_1970 = 4383
#: TAI − UTC from 2017-01-01 (IERS Bulletin C 52 and every one since).
TAI_MINUS_UTC_2017_S = 37


def primary_header(apid: int, seq: int, data_octets: int, *, secondary: bool = True) -> bytes:
    """Version 0, telemetry, the secondary-header flag, unsegmented (sequence flags 0b11)."""
    word0 = (0 << 13) | (0 << 12) | (int(secondary) << 11) | apid
    word1 = (0b11 << 14) | (seq % 16384)
    return struct.pack('>HHH', word0, word1, data_octets - 1)


def cuc_tai(utc_unix_ns: int, fine_octets: int = 2) -> bytes:
    """CUC 4+``fine_octets`` from 1958-01-01 TAI of a UTC instant after 2017-01-01."""
    tai_ns = utc_unix_ns + TAI_MINUS_UTC_2017_S * 10**9 + DAYS_1958_TO_1970 * 86_400 * 10**9
    coarse, rest = divmod(tai_ns, 10**9)
    fine = round(rest * (1 << (8 * fine_octets)) / 10**9)
    return struct.pack('>I', coarse) + fine.to_bytes(fine_octets, 'big')


@dataclass(frozen=True)
class ImuSample:
    """What one IMU packet (APID 100) carries."""

    utc_ns: int
    gyro: tuple[float, float, float]
    temp_counts: int


def imu_packet(seq: int, s: ImuSample) -> bytes:
    """APID 100: CUC 4+2, three float32 rates, a uint16 temperature count, 6+20 octets."""
    data = cuc_tai(s.utc_ns) + struct.pack('>fffH', *s.gyro, s.temp_counts)
    return primary_header(100, seq, len(data)) + data


def star_packet(seq: int, utc_ns: int, q: tuple[float, float, float, float], valid: int) -> bytes:
    """APID 200: CUC 4+2, four float64 quaternion components, a uint8 flag, 6+39 octets."""
    data = cuc_tai(utc_ns) + struct.pack('>ddddB', *q, valid)
    return primary_header(200, seq, len(data)) + data


IMU_LAYOUT = """\
[time]
code = "cuc"
coarse_octets = 4
fine_octets = 2
epoch = "1958-01-01T00:00:00"
scale = "TAI"

[apid.100]
name = "imu"
fields = [
  ["SHCOARSE", "uint", 32],
  ["SHFINE", "uint", 16],
  ["GYRO", "float(3)", 32],
  ["TEMP", "uint", 16],
]

[apid.100.calibration.TEMP]
polynomial = [-40.0, 0.03125]
unit = "K"

[apid.200]
name = "star"
csv = "star.csv"
"""

STAR_CSV = """\
name, data_type, bit_length
SHCOARSE, uint, 32
SHFINE, uint, 16
Q1, float, 64
Q2, float, 64
Q3, float, 64
Q4, float, 64
VALID, uint, 8
"""

__all__ = [
    'IMU_LAYOUT',
    'STAR_CSV',
    'ImuSample',
    'cuc_tai',
    'imu_packet',
    'primary_header',
    'star_packet',
]


def cds_tai_ps(utc_unix_ns: int) -> bytes:
    """CDS from 1958-01-01 TAI: 2 octets of days, 4 of ms of day, 4 of ps of ms (after 2017)."""
    tai_ns = utc_unix_ns + TAI_MINUS_UTC_2017_S * 10**9 + DAYS_1958_TO_1970 * 86_400 * 10**9
    days, of_day = divmod(tai_ns, 86_400 * 10**9)
    ms, ns = divmod(of_day, 10**6)
    return struct.pack('>HII', days, ms, ns * 1000)


def streams_as_packets(
    streams: dict[str, tuple[list[int], list[str], list[list[float]]]],
) -> tuple[bytes, str]:
    """Each stream (times, column names, rows of float64) as one APID (from 100); the layout.

    The packets carry a CDS time code with picoseconds (exact to the ns) and the row's values
    as big-endian float64 fields named as the columns, in time order across APIDs.
    """
    layout = ['[time]', 'code = "cds"', 'submillisecond_octets = 4', 'scale = "TAI"', '']
    tagged = []
    for k, (name, (times, names, rows)) in enumerate(sorted(streams.items())):
        apid = 100 + k
        fields = ', '.join(
            ['["DAYS", "uint", 16]', '["MS", "uint", 32]', '["PS", "uint", 32]']
            + [f'["{c}", "float", 64]' for c in names]
        )
        layout += [f'[apid.{apid}]', f'name = "{name}"', f'fields = [{fields}]', '']
        for seq, (t, row) in enumerate(zip(times, rows, strict=True)):
            data = cds_tai_ps(t) + struct.pack(f'>{len(names)}d', *row)
            tagged.append((t, apid, primary_header(apid, seq, len(data)) + data))
    tagged.sort(key=lambda x: (x[0], x[1]))
    return b''.join(p for _, _, p in tagged), '\n'.join(layout)
