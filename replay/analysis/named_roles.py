"""Roles of the numbers of logs without message types: CCSDS packets and parameter tables.

A packet's fields and a table's parameters carry names, not types, so ``draft-mission`` finds
the sensors there by name and checks them against the data:

- **Vectors**: three numbers whose names differ only by a last ``X``/``Y``/``Z`` or ``1``/``2``
  /``3`` (``GYRO_X``, ``gyro.rate.y``, ``MAG3``), or one array field of three.
- **Quaternions**: four numbers ending ``X``/``Y``/``Z``/``W``, ``1``…``4`` or ``0``…``3``, or an
  array of four, whose rows have unit norm (median within 1e-3). The names tell where the
  scalar is for ``…W`` (last) and ``…0`` (first); for ``…1``…``…4`` the replay decides it.
- **Roles** from the common stem: a gyro (``gyr``, ``rate``, ``omega``, ``angvel``), a
  magnetometer (``mag``, ``bfield``), a sun sensor (``sun``, ``css``, ``fss``); a quaternion is
  a star tracker's (``star``, ``str``, ``stt``, ``tracker``), the truth's (``truth``) or the
  onboard estimate's (any other).
- **Units**: the table's unit column or the packet calibration's unit when there is one; a
  magnetometer's from its field norm; a gyro without one is taken in rad/s, and said.

Parameters of one vector may be sampled a little apart: their pairing tolerance is measured
(the largest distance from the first parameter's epoch to the others' nearest sample, × 1.5).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ingest.log_layout import Layout
from ingest.read import read_pass
from ingest.stream import Pass
from ingest.stream_pairing import nearest_sample

_AXIS = re.compile(r'^(?P<stem>.*?)[_.\- ]?(?P<axis>[xyzwXYZW0-4])$')
_VECTOR_AXES = (('x', 'y', 'z'), ('1', '2', '3'))
_QUATERNION_AXES = (('x', 'y', 'z', 'w'), ('1', '2', '3', '4'), ('0', '1', '2', '3'))
_HINTS = (
    ('gyro', ('gyr', 'rate', 'omega', 'angvel', 'angular_velocity')),
    ('magnetometer', ('mag', 'bfield', 'b_field')),
    ('sun', ('sun', 'css', 'fss', 'dss')),
)
_UNITS = {'gyro': 'rad/s', 'magnetometer': 'T', 'sun': None}


@dataclass(frozen=True)
class Number:
    """One named number (or array) of the log: where it is and its values."""

    label: str
    topic: str
    field: str
    values: np.ndarray
    t_ns: np.ndarray
    unit: str | None


@dataclass(frozen=True)
class Group:
    """Numbers that make one vector or quaternion, in axis order."""

    stem: str
    members: tuple[Number, ...]
    kind: str  # vector | quaternion
    scalar: str | None = None  # a quaternion's: last (…W), first (…0), or None (…1 to …4)


def numbers(p: Pass) -> list[Number]:
    """Every numeric leaf of the pass: a table's parameters, a packet's fields."""
    out = []
    for topic, s in sorted(p.streams.items()):
        for fld, col in s.columns.items():
            v = np.asarray(col)
            if v.dtype.kind not in 'uif' or fld.startswith('raw.'):
                continue
            label = topic if p.format == 'table' else f'{topic}.{fld}'
            out.append(Number(label, topic, fld, v.astype(np.float64), s.t_ns, s.units.get(fld)))
    return out


def groups(items: list[Number]) -> list[Group]:
    """Vectors and quaternions among the numbers (see the module)."""
    found: list[Group] = []
    for n in items:  # arrays of three or four
        if n.values.ndim == 2 and n.values.shape[1] in (3, 4):
            found.append(Group(n.label, (n,), 'vector' if n.values.shape[1] == 3 else 'quaternion'))
    by_stem: dict[tuple[str, str], dict[str, Number]] = {}
    for n in items:
        m = _AXIS.match(n.label)
        if m and n.values.ndim == 1:
            key = (n.topic if n.topic != n.label else '', m['stem'])
            by_stem.setdefault(key, {})[m['axis'].lower()] = n
    for (_, stem), axes in sorted(by_stem.items()):
        for order in _QUATERNION_AXES:
            if all(a in axes for a in order) and _unit_norm([axes[a] for a in order]):
                scalar = {'w': 'last', '0': 'first'}.get(
                    order[-1] if order[-1] == 'w' else order[0]
                )
                found.append(Group(stem, tuple(axes[a] for a in order), 'quaternion', scalar))
                break
        else:
            for order in _VECTOR_AXES:
                if all(a in axes for a in order):
                    found.append(Group(stem, tuple(axes[a] for a in order), 'vector'))
                    break
    return found


def _aligned(members: list[Number]) -> np.ndarray | None:
    """The members' values side by side at the first one's epochs (each other's nearest)."""
    first = members[0].t_ns
    cols = [members[0].values]
    for m in members[1:]:
        if m.t_ns.size == 0:
            return None
        order = np.argsort(m.t_ns, kind='stable')
        pick, _ = nearest_sample(first, m.t_ns[order])
        cols.append(m.values[order][pick])
    return np.column_stack(cols)


def _unit_norm(members: list[Number]) -> bool:
    v = _aligned(members)
    if v is None or v.shape[0] == 0:
        return False
    return bool(abs(np.nanmedian(np.linalg.norm(v, axis=1)) - 1.0) < 1e-3)


def role_of(group: Group) -> str | None:
    """``gyro``, ``magnetometer``, ``sun`` or ``attitude`` from the stem; ``None`` if unnamed."""
    if group.kind == 'quaternion':
        return 'attitude'
    stem = group.stem.lower()
    for role, hints in _HINTS:
        if any(h in stem for h in hints):
            return role
    return None


#: How mission databases name a quaternion's direction (lower case, in the stem).
_BODY_FROM_GCRF = (
    'eci2b',
    'i2b',
    'gcrf2b',
    'j20002b',
    'eci_to_b',
    'eci2body',
    'from_eci',
    'from_gcrf',
    'from_j2000',
    'from_i_',
)
_GCRF_FROM_BODY = (
    'b2eci',
    'b2i',
    'body2eci',
    'b2gcrf',
    'b2j2000',
    'body_to_eci',
    'from_body',
    'from_b_',
)


def direction_of(group: Group) -> str | None:
    """``body_from_gcrf`` or ``gcrf_from_body`` when a quaternion's name says which, else ``None``.

    ``ECI2BODY``, ``Q_I2B`` (the inertial frame *to* the body: the rotation that takes GCRF
    coordinates into body ones) read as ``body_from_gcrf``; ``B2ECI``, ``BODY_TO_ECI`` as
    ``gcrf_from_body``. The replay still checks the declared reading against the gyro.
    """
    stem = group.stem.lower().replace('-', '_')
    hits = {
        d
        for d, names in (('body_from_gcrf', _BODY_FROM_GCRF), ('gcrf_from_body', _GCRF_FROM_BODY))
        if any(n in stem for n in names)
    }
    return hits.pop() if len(hits) == 1 else None


def pairing_tolerance_s(group: Group) -> float:
    """How far the members' samples lie from the first member's epochs (× 1.5), s."""
    first = group.members[0].t_ns
    worst = 0
    for m in group.members[1:]:
        t = np.sort(m.t_ns)
        if t.size == 0 or first.size == 0:
            continue
        _, gap = nearest_sample(first, t)
        worst = max(worst, int(np.percentile(gap, 99)))
    return 1.5 * worst * 1e-9


def read_numbers(log: Path, layouts: Layout | None) -> tuple[Pass, list[Group]]:
    """The pass and its vector and quaternion groups."""
    p = read_pass(log, layouts=layouts)
    return p, groups(numbers(p))


__all__ = [
    'Group',
    'Number',
    'direction_of',
    'groups',
    'numbers',
    'pairing_tolerance_s',
    'read_numbers',
    'role_of',
]
