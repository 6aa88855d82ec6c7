"""What the CCSDS attitude messages (AEM, APM) share: KVN lines, epochs, frames, attitudes.

Conventions, named once:

- A CCSDS quaternion (and Euler sequence) from frame A to frame B is a *frame transform*: the
  coordinates of a vector in B are ``from_quat(q_xyzw).inv().apply(v_A)`` in scipy's (active)
  convention, as Orekit reads them. ``attitude_from_values`` returns the spacecraft-from-
  reference rotation whatever the file's direction and which of A and B is the spacecraft.
- Euler sequences are intrinsic (each rotation about an axis of the frame the previous ones
  produced): ``312`` is ``ZXY``; B_from_A = ``from_euler('ZXY', angles).inv()``.
- Epochs are kept as integer nanoseconds counted uniformly in the file's own time system from
  1970-01-01T00:00:00 of that system (so values round-trip exactly); ``utc_ns`` converts UTC,
  TAI, TT and GPS with pyerfa's leap seconds.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sensors.timescales import utc_ns_from_gps_ns, utc_ns_from_tai_ns

#: Spacecraft frames (Orekit's SpacecraftBodyFrame base equipments), as name prefixes.
SPACECRAFT_FRAMES = (
    'SC_BODY', 'ACC', 'ACTUATOR', 'AST', 'CSS', 'DSS', 'ES', 'GYRO', 'IMU', 'IMU_FRAME', 'MAG',
    'MTA', 'RW', 'SA', 'SENSOR', 'STARTRACKER', 'TAM', 'INSTRUMENT',
)  # fmt: skip
TIME_SYSTEMS_TO_UTC = ('UTC', 'TAI', 'TT', 'GPS')
#: Time systems the standard names (SANA registry).
TIME_SYSTEMS = {
    'UTC', 'TAI', 'TT', 'GPS', 'TDB', 'TCB', 'TCG', 'UT1', 'GMST', 'MET', 'MRT', 'SCLK', 'GST',
    'BDT', 'GLONASS', 'QZSS', 'NAVIC', 'ET', 'TDT',
}  # fmt: skip
#: Celestial reference frames (name prefixes: ITRF-97, ITRF2000, IAU_MARS …).
CELESTIAL_FRAMES = (
    'EME2000', 'J2000', 'GCRF', 'ICRF', 'ITRF', 'ITRF93', 'ITRF97', 'ITRF2000', 'ITRF2005', 'ITRF2008',
    'ITRF2014', 'ITRF2020', 'TOD', 'MOD', 'TEME', 'GTOD', 'TDR', 'ECLIPJ2000', 'MCI', 'IAU', 'CIRF',
    'TIRF', 'EFG',
)  # fmt: skip
#: Orbit-relative frames this tool can build (SEZ, topocentric, is not one).
ORBIT_FRAMES = (
    'LVLH',
    'RSW',
    'QSW',
    'TNW',
    'NTW',
    'VNC',
    'RIC',
    'RTN',
    'VVLH',
    'EQW',
    'PQW',
    'LVLH_CCSDS',
)
_TT_MINUS_TAI_NS = 32_184_000_000


class AdmError(ValueError):
    """An attitude message is invalid; the message names the file, the line and what was expected."""


def fail(path: Path | str, line: int | None, message: str) -> AdmError:
    """An ``AdmError`` naming the file and line."""
    where = f'{path}' if line is None else f'{path}: line {line}'
    return AdmError(f'{where}: {message}')


@dataclass(frozen=True)
class KvnLine:
    """One non-blank line of a KVN message."""

    number: int
    key: str | None  # None for a data line
    value: str
    raw: str


def kvn_lines(text: str) -> list[KvnLine]:
    """Split KVN text into keyed and data lines (``COMMENT x`` has key COMMENT)."""
    out = []
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith('COMMENT'):
            out.append(KvnLine(k, 'COMMENT', line[7:].strip(), raw))
        elif '=' in line and re.match(r'^[A-Za-z_][A-Za-z0-9_]*\s*=', line):
            key, value = line.split('=', 1)
            out.append(KvnLine(k, key.strip().upper(), value.strip(), raw))
        elif line in ('META_START', 'META_STOP', 'DATA_START', 'DATA_STOP'):
            out.append(KvnLine(k, line, '', raw))
        else:
            out.append(KvnLine(k, None, line, raw))
    return out


def kvn_version(path: Path | str, lines: list[KvnLine], key: str, kind: str) -> float:
    """The version on a KVN message's first line (``CCSDS_AEM_VERS = 2.0``), checked."""
    if not lines or lines[0].key != key:
        raise fail(
            path,
            lines[0].number if lines else 1,
            f'expected {key} on the first line (not an {kind})',
        )
    try:
        version = float(lines[0].value)
    except ValueError:
        raise fail(
            path, lines[0].number, f'{key}: expected 1.0 or 2.0, found {lines[0].value!r}'
        ) from None
    if version not in (1.0, 2.0):
        raise fail(path, lines[0].number, f'{key}: expected 1.0 or 2.0, found {lines[0].value!r}')
    return version


def read_message_text(path: Path | str) -> str:
    """A message file's text; unreadable or non-UTF-8 files raise ``AdmError`` naming them."""
    path = Path(path)
    try:
        return path.read_text(encoding='utf-8')
    except OSError as exc:
        msg = f'{path}: cannot read ({exc.strerror})'
        raise AdmError(msg) from None
    except UnicodeDecodeError as exc:
        msg = f'{path}: byte {exc.start}: expected UTF-8 text'
        raise AdmError(msg) from None


_EPOCH = re.compile(r'^(\d{4})-(?:(\d{2})-(\d{2})|(\d{3}))T(\d{2}):(\d{2}):(\d{2})(?:\.(\d+))?Z?$')


def _days_from_civil(y: int, m: int, d: int) -> int:
    """Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's algorithm)."""
    y -= m <= 2
    era = (y if y >= 0 else y - 399) // 400
    yoe = y - era * 400
    doy = (153 * (m + (-3 if m > 2 else 9)) + 2) // 5 + d - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    return era * 146097 + doe - 719468


def parse_epoch(text: str) -> int:
    """CCSDS epoch (calendar or day-of-year, optional trailing Z) → integer ns of its scale.

    Raises:
        ValueError: If the text is not a CCSDS epoch.
    """
    m = _EPOCH.match(text.strip())
    if not m:
        msg = (
            f'expected an epoch (YYYY-MM-DDThh:mm:ss[.f] or YYYY-DDDThh:mm:ss[.f]), found {text!r}'
        )
        raise ValueError(msg)
    year, month, day, doy, hh, mi, ss, frac = m.groups()
    if doy is not None:
        days = _days_from_civil(int(year), 1, 1) + int(doy) - 1
    else:
        days = _days_from_civil(int(year), int(month), int(day))
    frac = frac or ''
    ns = int((frac + '000000000')[:9]) if frac else 0
    if len(frac) > 9 and int(frac[9]) >= 5:  # round beyond the nanosecond
        ns += 1
    return ((days * 86400 + int(hh) * 3600 + int(mi) * 60 + int(ss)) * 1_000_000_000) + ns


def format_epoch(t_ns: int) -> str:
    """Integer ns of a scale → ``YYYY-MM-DDThh:mm:ss.fffffffff`` (exact)."""
    days, rem = divmod(int(t_ns), 86_400_000_000_000)
    z = days + 719468
    era = (z if z >= 0 else z - 146096) // 146097
    doe = z - era * 146097
    yoe = (doe - doe // 1460 + doe // 36524 - doe // 146096) // 365
    y = yoe + era * 400
    doy = doe - (365 * yoe + yoe // 4 - yoe // 100)
    mp = (5 * doy + 2) // 153
    d = doy - (153 * mp + 2) // 5 + 1
    m = mp + (3 if mp < 10 else -9)
    y += m <= 2
    sec, ns = divmod(rem, 1_000_000_000)
    hh, sec = divmod(sec, 3600)
    mi, ss = divmod(sec, 60)
    return f'{y:04d}-{m:02d}-{d:02d}T{hh:02d}:{mi:02d}:{ss:02d}.{ns:09d}'


def utc_ns(t_ns: NDArray[np.int64] | int, time_system: str) -> NDArray[np.int64]:
    """Epochs of a time system → UTC ns (Unix-style count), through pyerfa's leap seconds.

    Raises:
        ValueError: For a time system other than UTC, TAI, TT or GPS.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    ts = time_system.upper()
    if ts == 'UTC':
        return t
    if ts == 'TAI':
        return utc_ns_from_tai_ns(t)
    if ts == 'TT':
        return utc_ns_from_tai_ns(t - _TT_MINUS_TAI_NS)
    if ts == 'GPS':
        return utc_ns_from_gps_ns(t)
    msg = f'time system {time_system}: expected one of {", ".join(TIME_SYSTEMS_TO_UTC)} to convert to UTC'
    raise ValueError(msg)


def is_spacecraft_frame(name: str) -> bool:
    """Whether a frame name is a spacecraft frame (SC_BODY_1, IMU_FRAME_1, STARTRACKER_2 …)."""
    n = name.upper().replace('-', '_')
    return any(
        n == p or n.startswith(p + '_') or re.fullmatch(p + r'\d*', n) for p in SPACECRAFT_FRAMES
    )


def frame_kind(name: str) -> str | None:
    """``spacecraft``, ``celestial`` or ``orbit`` for a frame name the tool knows, else ``None``."""
    if is_spacecraft_frame(name):
        return 'spacecraft'
    n = name.upper().replace('-', '')
    base = re.sub(r'_(INERTIAL|ROTATING)$', '', n)
    if base in ORBIT_FRAMES:
        return 'orbit'
    if any(
        n == c.replace('-', '')
        or n.startswith(c + '_')
        or (n.startswith(c) and n[len(c) :].isdigit())
        for c in CELESTIAL_FRAMES
    ):
        return 'celestial'
    return None


_AXES = {'1': 'X', '2': 'Y', '3': 'Z', 'X': 'X', 'Y': 'Y', 'Z': 'Z'}


def euler_sequence(text: str) -> str:
    """``312`` or ``ZXY`` → scipy's intrinsic sequence ``ZXY``.

    Raises:
        ValueError: For anything but three axes with no two consecutive equal.
    """
    t = text.strip().upper()
    if len(t) != 3 or any(c not in _AXES for c in t):
        msg = f'expected a rotation sequence of three axes (e.g. 312 or ZXY), found {text!r}'
        raise ValueError(msg)
    seq = ''.join(_AXES[c] for c in t)
    if seq[0] == seq[1] or seq[1] == seq[2]:
        msg = f'expected a rotation sequence without two consecutive equal axes, found {text!r}'
        raise ValueError(msg)
    return seq


def frame_transform(rotation_active: Rotation) -> Rotation:
    """The frame transform B_from_A of a CCSDS A→B quaternion or Euler rotation (its inverse)."""
    return rotation_active.inv()


def euler_rates_to_omega(
    seq: str, angles_rad: NDArray, rates_rad_s: NDArray
) -> NDArray[np.float64]:
    """Angular velocity, in the final (B) frame, of intrinsic Euler angles and their derivatives.

    For B = R₃ᵀR₂ᵀR₁ᵀ A (intrinsic e₁, e₂, e₃), ω_B = R₃ᵀR₂ᵀ e₁ θ̇₁ + R₃ᵀ e₂ θ̇₂ + e₃ θ̇₃.
    """
    unit = {'X': np.array([1.0, 0, 0]), 'Y': np.array([0, 1.0, 0]), 'Z': np.array([0, 0, 1.0])}
    a = np.atleast_2d(angles_rad)
    r = np.atleast_2d(rates_rad_s)
    r2 = Rotation.from_rotvec(unit[seq[1]] * a[:, 1:2])
    r3 = Rotation.from_rotvec(unit[seq[2]] * a[:, 2:3])
    w = (r2 * r3).inv().apply(unit[seq[0]]) * r[:, 0:1]
    w += r3.inv().apply(unit[seq[1]]) * r[:, 1:2]
    w += unit[seq[2]] * r[:, 2:3]
    return w


__all__ = [
    'CELESTIAL_FRAMES',
    'ORBIT_FRAMES',
    'SPACECRAFT_FRAMES',
    'TIME_SYSTEMS',
    'TIME_SYSTEMS_TO_UTC',
    'AdmError',
    'KvnLine',
    'euler_rates_to_omega',
    'euler_sequence',
    'fail',
    'format_epoch',
    'frame_kind',
    'frame_transform',
    'is_spacecraft_frame',
    'kvn_lines',
    'kvn_version',
    'parse_epoch',
    'read_message_text',
    'utc_ns',
]
