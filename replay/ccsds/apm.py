"""CCSDS Attitude Parameter Messages (APM, ADM versions 1 and 2): read KVN and XML.

An APM is one attitude at one epoch, in logical blocks: quaternion, Euler angles, angular
velocity (v2), spin, inertia, maneuvers. Version 1 writes the blocks as plain keywords
(``Q_FRAME_A``, ``EULER_FRAME_A`` …); version 2 delimits them (``QUAT_START`` … ``QUAT_STOP``)
and names the frames ``REF_FRAME_A/B``. Values may carry units in brackets (``10 [deg]``).
``Apm.attitude()`` gives the spacecraft-from-reference rotation and rate from the first
attitude block present (quaternion, then Euler, then spin). Errors name the file and line.

Euler rates are the angles' derivatives in sequence order, in v1 (``Z_RATE`` … in the order
of the sequence; Orekit reads them so, and with the angles of the quaternion block when the
Euler block has none, which reproduces its values) as in v2 (``ANGLE_n_DOT``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from replay.ccsds.aem import _parse_xml, xml_message_header
from replay.ccsds.attitude_types import attitude_from_values
from replay.ccsds.kvn import (
    TIME_SYSTEMS,
    AdmError,
    euler_rates_to_omega,
    euler_sequence,
    fail,
    frame_kind,
    kvn_lines,
    kvn_version,
    parse_epoch,
    read_message_text,
    utc_ns,
)

HEADER = {'CCSDS_APM_VERS', 'CREATION_DATE', 'ORIGINATOR', 'MESSAGE_ID'}
METADATA = {'OBJECT_NAME', 'OBJECT_ID', 'CENTER_NAME', 'TIME_SYSTEM'}
#: v1 keywords of each block.
V1_BLOCKS = {
    'quaternion': {'Q_FRAME_A', 'Q_FRAME_B', 'Q_DIR', 'Q1', 'Q2', 'Q3', 'QC', 'Q1_DOT', 'Q2_DOT', 'Q3_DOT', 'QC_DOT'},
    'euler': {'EULER_FRAME_A', 'EULER_FRAME_B', 'EULER_DIR', 'EULER_ROT_SEQ', 'RATE_FRAME', 'X_ANGLE', 'Y_ANGLE', 'Z_ANGLE', 'X_RATE', 'Y_RATE', 'Z_RATE'},
    'spin': {'SPIN_FRAME_A', 'SPIN_FRAME_B', 'SPIN_DIR', 'SPIN_ALPHA', 'SPIN_DELTA', 'SPIN_ANGLE', 'SPIN_ANGLE_VEL', 'NUTATION', 'NUTATION_PER', 'NUTATION_PHASE', 'MOMENTUM_ALPHA', 'MOMENTUM_DELTA', 'NUTATION_VEL'},
    'inertia': {'INERTIA_REF_FRAME', 'I11', 'I22', 'I33', 'I12', 'I13', 'I23'},
    'maneuver': {'MAN_EPOCH_START', 'MAN_DURATION', 'MAN_REF_FRAME', 'MAN_TOR_1', 'MAN_TOR_2', 'MAN_TOR_3'},
}  # fmt: skip
#: v2 blocks: delimiter name → (block, keywords).
V2_BLOCKS = {
    'QUAT': ('quaternion', {'REF_FRAME_A', 'REF_FRAME_B', 'Q1', 'Q2', 'Q3', 'QC', 'Q1_DOT', 'Q2_DOT', 'Q3_DOT', 'QC_DOT'}),
    'EULER': ('euler', {'REF_FRAME_A', 'REF_FRAME_B', 'EULER_ROT_SEQ', 'ANGLE_1', 'ANGLE_2', 'ANGLE_3', 'ANGLE_1_DOT', 'ANGLE_2_DOT', 'ANGLE_3_DOT'}),
    'ANGVEL': ('angvel', {'REF_FRAME_A', 'REF_FRAME_B', 'ANGVEL_FRAME', 'ANGVEL_X', 'ANGVEL_Y', 'ANGVEL_Z'}),
    'SPIN': ('spin', {'REF_FRAME_A', 'REF_FRAME_B', 'SPIN_ALPHA', 'SPIN_DELTA', 'SPIN_ANGLE', 'SPIN_ANGLE_VEL', 'NUTATION', 'NUTATION_PER', 'NUTATION_PHASE', 'MOMENTUM_ALPHA', 'MOMENTUM_DELTA', 'NUTATION_VEL'}),
    'INERTIA': ('inertia', {'INERTIA_REF_FRAME', 'IXX', 'IYY', 'IZZ', 'IXY', 'IXZ', 'IYZ'}),
    'MAN': ('maneuver', {'MAN_ID', 'MAN_PREV_ID', 'MAN_PURPOSE', 'MAN_BEGIN_TIME', 'MAN_EPOCH_START', 'MAN_END_TIME', 'MAN_DURATION', 'ACTUATOR_USED', 'MAN_REF_FRAME', 'MAN_TOR_X', 'MAN_TOR_Y', 'MAN_TOR_Z', 'MAN_TOR_1', 'MAN_TOR_2', 'MAN_TOR_3', 'MAN_DELTA_MASS'}),
}  # fmt: skip
_NUMERIC = re.compile(
    r'^(Q[123C](_DOT)?|[XYZ]_(ANGLE|RATE)|ANGLE_[123](_DOT)?|ANGVEL_[XYZ]|SPIN_(ALPHA|DELTA|ANGLE|ANGLE_VEL)|NUTATION(_PER|_PHASE|_VEL)?|MOMENTUM_(ALPHA|DELTA)|I[123]{2}|I[XYZ]{2}|MAN_(DURATION|TOR_[123XYZ]|DELTA_MASS))$'
)


@dataclass
class _Entry:
    value: str
    line: int
    number: float | None = None


@dataclass(frozen=True)
class Apm:
    """An attitude parameter message.

    Attributes:
        version: ``CCSDS_APM_VERS``.
        header: Header keywords.
        metadata: Object and time system.
        epoch_ns: The epoch, integer ns of the time system.
        blocks: Logical blocks by name (``quaternion``, ``euler``, ``angvel``, ``spin``,
            ``inertia``): keyword → value (numbers as floats, units dropped).
        maneuvers: Maneuver blocks, in order.
        comments: All comments, in order.
        path: Where it was read from.
    """

    version: float
    header: dict[str, str]
    metadata: dict[str, str]
    epoch_ns: int
    blocks: dict[str, dict[str, str | float]]
    maneuvers: list[dict[str, str | float]] = field(default_factory=list)
    comments: list[str] = field(default_factory=list)
    path: Path | None = None

    @property
    def time_system(self) -> str:
        """The epoch's time system."""
        return self.metadata['TIME_SYSTEM'].upper()

    @property
    def epoch_utc_ns(self) -> int:
        """The epoch in UTC ns."""
        return int(utc_ns(self.epoch_ns, self.time_system))

    def attitude(self) -> tuple[Rotation, NDArray[np.float64], str, str]:
        """(spacecraft_from_reference, rate rad/s in spacecraft axes (NaN if none), reference, spacecraft)."""
        for name in ('quaternion', 'euler', 'spin'):
            if name in self.blocks:
                return _block_attitude(self, name)
        msg = f'{self.path}: no attitude block'
        raise AdmError(msg)

    def inertia(self) -> NDArray[np.float64] | None:
        """The inertia matrix, kg·m², in ``INERTIA_REF_FRAME`` (None when not given)."""
        b = self.blocks.get('inertia')
        if b is None:
            return None
        get = (
            (lambda k: float(b.get(k, 0.0)))
            if 'IXX' in b
            else (
                lambda k: float(
                    b.get(
                        {
                            'IXX': 'I11',
                            'IYY': 'I22',
                            'IZZ': 'I33',
                            'IXY': 'I12',
                            'IXZ': 'I13',
                            'IYZ': 'I23',
                        }[k],
                        0.0,
                    )
                )
            )
        )
        return np.array(
            [
                [get('IXX'), get('IXY'), get('IXZ')],
                [get('IXY'), get('IYY'), get('IYZ')],
                [get('IXZ'), get('IYZ'), get('IZZ')],
            ]
        )


def _frames(apm: Apm, block: dict, name: str) -> tuple[str, str, str]:
    if apm.version >= 2.0:
        return block['REF_FRAME_A'], block['REF_FRAME_B'], 'A2B'
    prefix = {'quaternion': 'Q', 'euler': 'EULER', 'spin': 'SPIN'}[name]
    return (
        block[f'{prefix}_FRAME_A'],
        block[f'{prefix}_FRAME_B'],
        str(block.get(f'{prefix}_DIR', 'A2B')).upper(),
    )


def _block_attitude(apm: Apm, name: str) -> tuple[Rotation, NDArray[np.float64], str, str]:
    b = apm.blocks[name]
    fa, fb, direction = _frames(apm, b, name)
    meta = {
        'REF_FRAME_A': fa,
        'REF_FRAME_B': fb,
        'ATTITUDE_DIR': direction,
        'QUATERNION_TYPE': 'LAST',
    }
    version = 1.0  # the rows below are built in the v1 layouts
    if name == 'quaternion':
        q = [float(b[k]) for k in ('Q1', 'Q2', 'Q3', 'QC')]
        if all(f'{k}_DOT' in b for k in ('Q1', 'Q2', 'Q3', 'QC')):
            row = q + [float(b[f'{k}_DOT']) for k in ('Q1', 'Q2', 'Q3', 'QC')]
            rot, omega = attitude_from_values(
                'QUATERNION/DERIVATIVE', meta, np.array([row]), version
            )
        else:
            rot, omega = attitude_from_values('QUATERNION', meta, np.array([q]), version)
    elif name == 'euler':
        seq = euler_sequence(str(b['EULER_ROT_SEQ']))
        meta['EULER_ROT_SEQ'] = seq
        if apm.version >= 2.0:
            angles = [float(b[f'ANGLE_{k}']) for k in (1, 2, 3)]
            if all(f'ANGLE_{k}_DOT' in b for k in (1, 2, 3)):
                row = angles + [float(b[f'ANGLE_{k}_DOT']) for k in (1, 2, 3)]
                rot, omega = attitude_from_values(
                    'EULER_ANGLE/DERIVATIVE', meta, np.array([row]), 2.0
                )
            else:
                rot, omega = attitude_from_values('EULER_ANGLE', meta, np.array([angles]), 2.0)
        else:
            angles = b['_angles']  # in sequence order, checked at reading
            rot, omega = attitude_from_values('EULER_ANGLE', meta, np.array([angles]), version)
    else:
        row = [float(b[k]) for k in ('SPIN_ALPHA', 'SPIN_DELTA', 'SPIN_ANGLE', 'SPIN_ANGLE_VEL')]
        rot, omega = attitude_from_values('SPIN', meta, np.array([row]), version)
    if apm.version < 2.0 and np.isnan(omega).all() and '_rates' in apm.blocks.get('euler', {}):
        omega = np.reshape(_v1_euler_rate(apm, rot[0] if rot.single is False else rot), (1, 3))
    if 'angvel' in apm.blocks:
        av = apm.blocks['angvel']
        w = np.radians([float(av[f'ANGVEL_{ax}']) for ax in 'XYZ'])
        omega = (w if frame_kind(str(av['ANGVEL_FRAME'])) == 'spacecraft' else rot.apply(w))[
            None, :
        ]
    sc, ref = (fb, fa) if frame_kind(fb) == 'spacecraft' else (fa, fb)
    return rot[0], omega[0], ref, sc


def _v1_euler_rate(apm: Apm, sc_from_ref: Rotation) -> NDArray[np.float64]:
    """The v1 Euler block's rates as the spacecraft's rate in its own axes, rad/s.

    The rates are the angles' derivatives in sequence order, as Orekit reads them; the angles
    are the block's or, when it has none, those of the attitude already known (``sc_from_ref``).
    """
    b = apm.blocks['euler']
    fa, fb, direction = _frames(apm, b, 'euler')
    seq = euler_sequence(str(b['EULER_ROT_SEQ']))
    end = fb if direction == 'A2B' else fa
    end_is_sc = frame_kind(end) == 'spacecraft'
    end_from_start = sc_from_ref if end_is_sc else sc_from_ref.inv()
    angles = (
        np.asarray(b['_angles'])
        if '_angles' in b
        else np.degrees(end_from_start.inv().as_euler(seq))
    )
    omega_end = euler_rates_to_omega(seq, np.radians(angles)[None], np.radians(b['_rates'])[None])[
        0
    ]
    return omega_end if end_is_sc else -sc_from_ref.apply(omega_end)


def _value(path, key: str, text: str, line: int) -> _Entry:
    raw = re.sub(r'\s*\[[^\]]*\]\s*$', '', text).strip()
    entry = _Entry(raw, line)
    if _NUMERIC.match(key):
        try:
            entry.number = float(raw)
        except ValueError:
            raise fail(path, line, f'{key}: expected a number, found {text!r}') from None
    return entry


def _check_blocks(
    path, version: float, blocks: dict[str, dict[str, _Entry]], first_line: int
) -> None:
    attitude_blocks = [b for b in ('quaternion', 'euler', 'spin') if b in blocks]
    if not blocks:
        raise fail(
            path, first_line, 'data: no logical block (expected a quaternion, Euler, spin … block)'
        )
    if not attitude_blocks:
        # an angular velocity alone is not an attitude
        raise fail(
            path, first_line, 'data: no attitude (expected a quaternion, Euler or spin block)'
        )
    for name in attitude_blocks + (['angvel'] if 'angvel' in blocks else []):
        b = blocks[name]
        line = min(e.line for e in b.values())
        if version >= 2.0:
            keys = ('REF_FRAME_A', 'REF_FRAME_B')
        else:
            prefix = {'quaternion': 'Q', 'euler': 'EULER', 'spin': 'SPIN', 'angvel': 'ANGVEL'}[name]
            keys = (f'{prefix}_FRAME_A', f'{prefix}_FRAME_B')
        for k in keys:
            if k not in b:
                raise fail(path, line, f'{name} block: {k} missing')
        kinds = [frame_kind(b[k].value) for k in keys]
        for k, kind in zip(keys, kinds, strict=True):
            if kind is None:
                raise fail(
                    path,
                    b[k].line,
                    f'{k}: unknown or unsupported frame {b[k].value!r} (expected a celestial, orbit-relative or spacecraft frame)',
                )
        if kinds.count('spacecraft') != 1:
            raise fail(
                path,
                b[keys[0]].line,
                f'{name} block: expected exactly one spacecraft frame, found {b[keys[0]].value!r} and {b[keys[1]].value!r}',
            )
        if name == 'quaternion':
            for k in ('Q1', 'Q2', 'Q3', 'QC'):
                if k not in b:
                    raise fail(path, line, f'quaternion block: {k} missing')
        if name == 'euler':
            if 'EULER_ROT_SEQ' not in b:
                raise fail(path, line, 'Euler block: EULER_ROT_SEQ missing')
            try:
                seq = euler_sequence(b['EULER_ROT_SEQ'].value)
            except ValueError as exc:
                raise fail(path, b['EULER_ROT_SEQ'].line, f'EULER_ROT_SEQ: {exc}') from None
            if version >= 2.0:
                for k in ('ANGLE_1', 'ANGLE_2', 'ANGLE_3'):
                    if k not in b:
                        raise fail(path, line, f'Euler block: {k} missing')
        if name == 'spin':
            for k in ('SPIN_ALPHA', 'SPIN_DELTA', 'SPIN_ANGLE', 'SPIN_ANGLE_VEL'):
                if k not in b:
                    raise fail(path, line, f'spin block: {k} missing')
    _ = seq if 'euler' in blocks else None


def _v1_euler_angles(path, entries: list[tuple[str, _Entry]], seq: str) -> list[float] | None:
    """v1 angles (X_ANGLE …) in sequence order; each appearance must match its position."""
    angles = [(k, e) for k, e in entries if k.endswith('_ANGLE')]
    if not angles:
        return None
    if len(angles) != 3:
        raise fail(
            path,
            angles[-1][1].line,
            f'Euler block: expected three angles for {seq}, found {len(angles)}',
        )
    out = []
    for pos, (k, e) in enumerate(angles):
        if k[0] != seq[pos]:
            raise fail(
                path,
                e.line,
                f'{k}: expected {seq[pos]}_ANGLE as rotation {pos + 1} of the sequence {seq}',
            )
        out.append(e.number)
    return out


def _finish(
    path,
    version,
    header,
    metadata,
    meta_lines,
    epoch_entry,
    blocks_raw,
    maneuvers,
    comments,
    first_data_line,
    ordered_euler,
) -> Apm:
    for k in ('OBJECT_NAME', 'OBJECT_ID', 'TIME_SYSTEM'):
        if k not in metadata:
            raise fail(path, None, f'metadata: {k} missing (required)')
    if metadata['TIME_SYSTEM'].upper() not in TIME_SYSTEMS:
        raise fail(
            path,
            meta_lines['TIME_SYSTEM'],
            f'TIME_SYSTEM: expected one of {", ".join(sorted(TIME_SYSTEMS))}, found {metadata["TIME_SYSTEM"]!r}',
        )
    if epoch_entry is None:
        raise fail(path, first_data_line, 'data: EPOCH missing')
    try:
        epoch_ns = parse_epoch(epoch_entry.value)
    except ValueError as exc:
        raise fail(path, epoch_entry.line, f'EPOCH: {exc}') from None
    _check_blocks(path, version, blocks_raw, first_data_line)
    blocks: dict[str, dict[str, str | float]] = {}
    for name, b in blocks_raw.items():
        blocks[name] = {k: (e.number if e.number is not None else e.value) for k, e in b.items()}
    if version < 2.0 and 'euler' in blocks_raw:
        seq = euler_sequence(blocks_raw['euler']['EULER_ROT_SEQ'].value)
        angles = _v1_euler_angles(path, ordered_euler, seq)
        rates = [(k, e) for k, e in ordered_euler if k.endswith('_RATE')]
        seen = set()
        for k, e in rates:
            if k in seen and len(set(seq)) == 3:
                raise fail(path, e.line, f'{k}: repeated')
            seen.add(k)
        if len(rates) == 3:
            for pos, (k, e) in enumerate(rates):
                if k[0] != seq[pos]:
                    raise fail(
                        path,
                        e.line,
                        f'{k}: expected {seq[pos]}_RATE as rate {pos + 1} of the sequence {seq}',
                    )
            blocks['euler']['_rates'] = [e.number for _, e in rates]  # type: ignore[assignment]
        if angles is None:
            if 'quaternion' not in blocks:
                raise fail(path, first_data_line, 'Euler block: angles missing')
        else:
            blocks['euler']['_angles'] = angles  # type: ignore[assignment]
    return Apm(version, header, metadata, epoch_ns, blocks, maneuvers, comments, path)


def _read_kvn(path: Path, text: str) -> Apm:
    lines = kvn_lines(text)
    version = kvn_version(path, lines, 'CCSDS_APM_VERS', 'APM')
    header, metadata, meta_lines, comments = {'CCSDS_APM_VERS': lines[0].value}, {}, {}, []
    blocks: dict[str, dict[str, _Entry]] = {}
    maneuvers: list[dict] = []
    ordered_euler: list[tuple[str, _Entry]] = []
    epoch = None
    current: tuple[str, str] | None = None  # v2: (delimiter, block)
    first_data_line = None
    v1_owner = {k: name for name, keys in V1_BLOCKS.items() for k in keys}
    for ln in lines[1:]:
        key = ln.key
        if key == 'COMMENT':
            comments.append(ln.value)
            continue
        if key is None:
            m = re.fullmatch(r'([A-Z]+)_(START|STOP)', ln.value.strip())
            if version >= 2.0 and m and m.group(1) in V2_BLOCKS:
                if m.group(2) == 'START':
                    if current is not None:
                        raise fail(path, ln.number, f'{ln.value}: {current[0]}_STOP expected first')
                    current = (m.group(1), V2_BLOCKS[m.group(1)][0])
                    if current[1] == 'maneuver':
                        maneuvers.append({})
                    elif current[1] in blocks:
                        raise fail(path, ln.number, f'{ln.value}: a second {current[1]} block')
                    else:
                        blocks[current[1]] = {}
                    first_data_line = first_data_line or ln.number
                else:
                    if current is None or current[0] != m.group(1):
                        raise fail(path, ln.number, f'{ln.value}: no {m.group(1)}_START before it')
                    current = None
                continue
            raise fail(path, ln.number, f'unexpected line {ln.raw.strip()!r}')
        if key in HEADER and not metadata:
            header[key] = ln.value
        elif key in METADATA and epoch is None:
            metadata[key] = ln.value
            meta_lines[key] = ln.number
        elif key == 'EPOCH' and current is None and epoch is None:
            epoch = _Entry(ln.value, ln.number)
            first_data_line = first_data_line or ln.number
        elif version >= 2.0 and current is not None and key in V2_BLOCKS[current[0]][1]:
            entry = _value(path, key, ln.value, ln.number)
            target = maneuvers[-1] if current[1] == 'maneuver' else blocks[current[1]]
            if key in target:
                raise fail(path, ln.number, f'{key}: repeated in the {current[1]} block')
            target[key] = (
                entry.number
                if current[1] == 'maneuver' and entry.number is not None
                else (entry if current[1] != 'maneuver' else entry.value)
            )
        elif version < 2.0 and key in v1_owner:
            name = v1_owner[key]
            entry = _value(path, key, ln.value, ln.number)
            if name == 'maneuver':
                if key == 'MAN_EPOCH_START' or not maneuvers:
                    maneuvers.append({})
                maneuvers[-1][key] = entry.number if entry.number is not None else entry.value
                continue
            b = blocks.setdefault(name, {})
            if name == 'euler':
                ordered_euler.append((key, entry))
            if key in b and not (name == 'euler' and key.endswith('_ANGLE')):
                raise fail(path, ln.number, f'{key}: repeated')
            b[key] = entry
            first_data_line = first_data_line or ln.number
        else:
            raise fail(
                path,
                ln.number,
                f'unexpected keyword {ln.raw.strip()!r} in an APM version {version}',
            )
    if current is not None:
        raise fail(path, None, f'{current[0]}_START without {current[0]}_STOP')
    return _finish(
        path,
        version,
        header,
        metadata,
        meta_lines,
        epoch,
        blocks,
        maneuvers,
        comments,
        first_data_line or lines[-1].number,
        ordered_euler,
    )


_XML_BLOCKS = {
    'quaternionState': 'quaternion', 'quaternionAttitude': 'quaternion', 'eulerElementsThree': 'euler',
    'eulerAngleState': 'euler', 'eulerAngles': 'euler', 'angularVelocity': 'angvel', 'spin': 'spin',
    'spinState': 'spin', 'spacecraftParameters': 'inertia', 'inertia': 'inertia',
    'maneuverParameters': 'maneuver', 'maneuver': 'maneuver',
}  # fmt: skip


def _read_xml(path: Path, text: str) -> Apm:
    root = _parse_xml(path, text)
    version, header, comments, body = xml_message_header(
        path, root, 'apm', HEADER, default_version='1.0'
    )
    segments = [c for c in body.children if c.tag == 'segment']
    if len(segments) != 1:
        raise fail(path, body.line, f'body: expected one <segment>, found {len(segments)}')
    seg = segments[0]
    metas = [c for c in seg.children if c.tag == 'metadata']
    data = seg.find('data')
    if len(metas) != 1 or data is None:
        raise fail(
            path,
            seg.line,
            f'segment: expected one <metadata> and a <data>, found {len(metas)} metadata',
        )
    metadata, meta_lines = {}, {}
    for c in metas[0].children:
        if c.tag == 'COMMENT':
            comments.append(c.text)
        elif c.tag in METADATA:
            metadata[c.tag], meta_lines[c.tag] = c.text, c.line
        else:
            raise fail(path, c.line, f'metadata: unexpected <{c.tag}>')
    blocks: dict[str, dict[str, _Entry]] = {}
    maneuvers: list[dict] = []
    ordered_euler: list[tuple[str, _Entry]] = []
    epoch = None
    for node in data.children:
        if node.tag == 'COMMENT':
            comments.append(node.text)
            continue
        if node.tag == 'EPOCH':
            epoch = _Entry(node.text, node.line)
            continue
        name = _XML_BLOCKS.get(node.tag)
        if name is None:
            raise fail(path, node.line, f'data: unexpected <{node.tag}>')
        entries: dict[str, _Entry] = {}
        for leaf in node.leaves():
            if leaf.tag == 'COMMENT':
                comments.append(leaf.text)
                continue
            key = leaf.attrs.get('angle') or leaf.attrs.get('rate') or leaf.tag
            if leaf.tag == 'EPOCH':
                epoch = _Entry(leaf.text, leaf.line)
                continue
            entry = _value(path, key, leaf.text, leaf.line)
            if name == 'euler':
                ordered_euler.append((key, entry))
            entries[key] = entry
        if name == 'maneuver':
            maneuvers.append(
                {k: (e.number if e.number is not None else e.value) for k, e in entries.items()}
            )
        else:
            blocks[name] = entries
    return _finish(
        path,
        version,
        header,
        metadata,
        meta_lines,
        epoch,
        blocks,
        maneuvers,
        comments,
        data.line,
        ordered_euler,
    )


def read_apm(path: Path | str) -> Apm:
    """Read an APM (KVN or XML, by content).

    Raises:
        AdmError: Naming the file, the line and what was expected.
    """
    path = Path(path)
    text = read_message_text(path)
    return _read_xml(path, text) if text.lstrip().startswith('<') else _read_kvn(path, text)


__all__ = ['Apm', 'read_apm']
