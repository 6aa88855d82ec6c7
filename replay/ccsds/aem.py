"""CCSDS Attitude Ephemeris Messages (AEM, ADM versions 1 and 2): read KVN and XML, write KVN.

``read_aem`` returns an ``Aem`` of segments; each segment keeps its metadata (ordered, as
written), its comments, its epochs (integer ns of the segment's time system) and its data rows
as written (degrees, the file's quaternion order), so that ``write_aem`` round-trips exactly.
``AemSegment.spacecraft_from_reference`` and ``.omega_spacecraft`` give the attitude and rate
whatever the file's conventions (see ``ccsds_attitude``). Errors name the file, the line and
what was expected; unknown keywords, keywords of the other version, keywords inside a data
block, malformed numbers and rotation sequences are all rejected.
"""

from __future__ import annotations

import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ingest.atomic import atomic_output, refuse_overwrite_input
from replay.ccsds.attitude_types import (
    COLUMNS,
    V1_TYPES,
    V2_TYPES,
    attitude_from_values,
    endpoints,
    scalar_first,
)
from replay.ccsds.kvn import (
    euler_sequence,
    fail,
    format_epoch,
    is_spacecraft_frame,
    kvn_lines,
    kvn_version,
    parse_epoch,
    read_message_text,
    utc_ns,
)

HEADER_KEYS = {'CCSDS_AEM_VERS', 'CREATION_DATE', 'ORIGINATOR', 'MESSAGE_ID'}
META_KEYS_COMMON = {
    'OBJECT_NAME', 'OBJECT_ID', 'CENTER_NAME', 'REF_FRAME_A', 'REF_FRAME_B', 'TIME_SYSTEM',
    'START_TIME', 'USEABLE_START_TIME', 'USEABLE_STOP_TIME', 'STOP_TIME', 'ATTITUDE_TYPE',
    'EULER_ROT_SEQ', 'INTERPOLATION_METHOD', 'INTERPOLATION_DEGREE',
}  # fmt: skip
META_KEYS_V1 = {'ATTITUDE_DIR', 'QUATERNION_TYPE', 'RATE_FRAME'}
META_KEYS_V2 = {'ANGVEL_FRAME'}
REQUIRED_META = (
    'OBJECT_NAME',
    'OBJECT_ID',
    'REF_FRAME_A',
    'REF_FRAME_B',
    'TIME_SYSTEM',
    'START_TIME',
    'STOP_TIME',
    'ATTITUDE_TYPE',
)


@dataclass(frozen=True)
class AemSegment:
    """One metadata block and its data.

    Attributes:
        version: The message version (1.0 or 2.0).
        metadata: Keywords and values as written (upper-case keys, file order).
        comments: Metadata comments.
        data_comments: Comments of the data block.
        t_ns: Epochs, integer ns of the segment's ``TIME_SYSTEM`` since its 1970-01-01.
        values: Data rows as written, (N, columns).
        lines: Line of each row in the file (0 for rows not read from a file).
    """

    version: float
    metadata: dict[str, str]
    comments: list[str]
    data_comments: list[str]
    t_ns: NDArray[np.int64]
    values: NDArray[np.float64]
    lines: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def attitude_type(self) -> str:
        """The attitude type, upper case."""
        return self.metadata['ATTITUDE_TYPE'].upper()

    @property
    def time_system(self) -> str:
        """The time system of the epochs."""
        return self.metadata['TIME_SYSTEM'].upper()

    @property
    def t_utc_ns(self) -> NDArray[np.int64]:
        """Epochs converted to UTC ns (Unix-style count, as ``ingest`` times are)."""
        return utc_ns(self.t_ns, self.time_system)

    @property
    def reference_frame(self) -> str:
        """The frame the attitude is given with respect to."""
        start, end, end_is_sc = endpoints(self.metadata, self.version)
        return start if end_is_sc else end

    @property
    def spacecraft_frame(self) -> str:
        """The spacecraft frame."""
        start, end, end_is_sc = endpoints(self.metadata, self.version)
        return end if end_is_sc else start

    def attitude(self) -> tuple[Rotation, NDArray[np.float64]]:
        """(spacecraft_from_reference rotations, spacecraft rate w.r.t. the reference in spacecraft axes, rad/s)."""
        return attitude_from_values(self.attitude_type, self.metadata, self.values, self.version)

    @property
    def spacecraft_from_reference(self) -> Rotation:
        """The attitude at each epoch."""
        return self.attitude()[0]

    @property
    def omega_spacecraft(self) -> NDArray[np.float64]:
        """The rate at each epoch, rad/s (NaN for types without a rate)."""
        return self.attitude()[1]


@dataclass(frozen=True)
class Aem:
    """An attitude ephemeris message.

    Attributes:
        version: ``CCSDS_AEM_VERS``.
        header: Header keywords (file order).
        header_comments: Header comments.
        segments: The segments, in file order.
        path: Where it was read from (``None`` if built in memory).
    """

    version: float
    header: dict[str, str]
    header_comments: list[str]
    segments: list[AemSegment]
    path: Path | None = None


def _check_metadata(
    path, line_of: dict[str, int], meta: dict[str, str], version: float, start_line: int
) -> None:
    for key in REQUIRED_META:
        if key not in meta:
            raise fail(path, start_line, f'metadata: {key} missing (required)')
    at = meta['ATTITUDE_TYPE'].upper()
    allowed = V2_TYPES if version >= 2.0 else V1_TYPES
    if at not in allowed:
        raise fail(
            path,
            line_of['ATTITUDE_TYPE'],
            f'ATTITUDE_TYPE: expected one of {", ".join(sorted(allowed))} in version {version}, found {meta["ATTITUDE_TYPE"]!r}',
        )
    if 'EULER_ROT_SEQ' in meta:
        try:
            euler_sequence(meta['EULER_ROT_SEQ'])
        except ValueError as exc:
            raise fail(path, line_of['EULER_ROT_SEQ'], f'EULER_ROT_SEQ: {exc}') from None
    elif at.startswith('EULER_ANGLE'):
        raise fail(path, start_line, 'metadata: EULER_ROT_SEQ missing (required for Euler angles)')
    for key in ('START_TIME', 'STOP_TIME', 'USEABLE_START_TIME', 'USEABLE_STOP_TIME'):
        if key in meta:
            try:
                parse_epoch(meta[key])
            except ValueError as exc:
                raise fail(path, line_of[key], f'{key}: {exc}') from None
    if version < 2.0 and meta.get('ATTITUDE_DIR', 'A2B').upper() not in ('A2B', 'B2A'):
        raise fail(
            path,
            line_of['ATTITUDE_DIR'],
            f'ATTITUDE_DIR: expected A2B or B2A, found {meta["ATTITUDE_DIR"]!r}',
        )
    if not (is_spacecraft_frame(meta['REF_FRAME_A']) or is_spacecraft_frame(meta['REF_FRAME_B'])):
        raise fail(
            path,
            line_of['REF_FRAME_A'],
            f'REF_FRAME_A/B: expected one spacecraft frame (SC_BODY_n, IMU_FRAME_n …), found {meta["REF_FRAME_A"]!r} and {meta["REF_FRAME_B"]!r}',
        )


def _read_kvn(path: Path, text: str) -> Aem:
    lines = kvn_lines(text)
    version = kvn_version(path, lines, 'CCSDS_AEM_VERS', 'AEM')
    header: dict[str, str] = {'CCSDS_AEM_VERS': lines[0].value}
    header_comments: list[str] = []
    segments: list[AemSegment] = []
    i = 1
    meta_keys = META_KEYS_COMMON | (META_KEYS_V2 if version >= 2.0 else META_KEYS_V1)
    other = META_KEYS_V1 if version >= 2.0 else META_KEYS_V2
    while i < len(lines) and lines[i].key not in ('META_START',):
        ln = lines[i]
        if ln.key == 'COMMENT':
            header_comments.append(ln.value)
        elif ln.key in HEADER_KEYS:
            header[ln.key] = ln.value
        else:
            raise fail(
                path,
                ln.number,
                f'header: unexpected {ln.raw.strip()!r} (expected COMMENT, CREATION_DATE, ORIGINATOR, MESSAGE_ID or META_START)',
            )
        i += 1
    for key in ('CREATION_DATE', 'ORIGINATOR'):
        if key not in header:
            raise fail(path, None, f'header: {key} missing (required)')
    while i < len(lines):
        ln = lines[i]
        if ln.key != 'META_START':
            raise fail(path, ln.number, f'expected META_START, found {ln.raw.strip()!r}')
        start_line = ln.number
        i += 1
        meta: dict[str, str] = {}
        line_of: dict[str, int] = {}
        comments: list[str] = []
        while i < len(lines) and lines[i].key != 'META_STOP':
            ln = lines[i]
            if ln.key == 'COMMENT':
                comments.append(ln.value)
            elif ln.key in meta_keys:
                meta[ln.key] = ln.value
                line_of[ln.key] = ln.number
            elif ln.key in other:
                raise fail(
                    path, ln.number, f'{ln.key}: keyword not allowed in AEM version {version}'
                )
            else:
                raise fail(path, ln.number, f'metadata: unexpected {ln.raw.strip()!r}')
            i += 1
        if i >= len(lines):
            raise fail(path, start_line, 'META_START without META_STOP')
        _check_metadata(path, line_of, meta, version, start_line)
        i += 1
        if i >= len(lines) or lines[i].key != 'DATA_START':
            where = lines[i].number if i < len(lines) else None
            found = lines[i].raw.strip() if i < len(lines) else 'the end of the file'
            raise fail(path, where, f'expected DATA_START after the metadata, found {found!r}')
        i += 1
        ncol = COLUMNS[meta['ATTITUDE_TYPE'].upper()]
        t_list, rows, row_lines, data_comments = [], [], [], []
        while i < len(lines) and lines[i].key != 'DATA_STOP':
            ln = lines[i]
            if ln.key == 'COMMENT':
                data_comments.append(ln.value)
                i += 1
                continue
            if ln.key is not None:
                raise fail(path, ln.number, f'data: unexpected keyword {ln.raw.strip()!r}')
            fields = ln.value.split()
            if len(fields) != ncol + 1:
                raise fail(
                    path,
                    ln.number,
                    f'data: expected an epoch and {ncol} numbers for {meta["ATTITUDE_TYPE"]}, found {len(fields)} fields: {ln.value!r}',
                )
            try:
                t_list.append(parse_epoch(fields[0]))
                rows.append([float(x) for x in fields[1:]])
            except ValueError:
                raise fail(
                    path,
                    ln.number,
                    f'data: expected an epoch and {ncol} numbers, found {ln.value!r}',
                ) from None
            row_lines.append(ln.number)
            i += 1
        if i >= len(lines):
            raise fail(path, start_line, 'DATA_START without DATA_STOP')
        i += 1
        segments.append(
            AemSegment(
                version,
                meta,
                comments,
                data_comments,
                np.array(t_list, dtype=np.int64),
                np.array(rows, dtype=np.float64).reshape(-1, ncol),
                np.array(row_lines, dtype=np.int64),
            )
        )
    if not segments:
        raise fail(path, None, 'no segment (expected META_START)')
    return Aem(version, header, header_comments, segments, path)


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    line: int
    text: str = ''
    children: list[_Node] = field(default_factory=list)

    def find(self, tag: str) -> _Node | None:
        return next((c for c in self.children if c.tag == tag), None)

    def leaves(self) -> list[_Node]:
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaves()]


def _parse_xml(path: Path, text: str) -> _Node:
    parser = xml.parsers.expat.ParserCreate()
    stack: list[_Node] = []
    root: list[_Node] = []

    def start(tag, attrs):
        node = _Node(tag.split(':')[-1], dict(attrs), parser.CurrentLineNumber)
        (stack[-1].children if stack else root).append(node)
        stack.append(node)

    def end(_tag):
        node = stack.pop()
        node.text = node.text.strip()

    def chars(data):
        if stack:
            stack[-1].text += data

    parser.StartElementHandler, parser.EndElementHandler, parser.CharacterDataHandler = (
        start,
        end,
        chars,
    )
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as exc:
        raise fail(
            path, exc.lineno, f'invalid XML ({xml.parsers.expat.ErrorString(exc.code)})'
        ) from None
    return root[0]


#: XML leaf names of each type's columns, in KVN order (quaternion orders handled apart).
_XML_ANGLES = ('rotation1', 'rotation2', 'rotation3')
_XML_SPIN = ('SPIN_ALPHA', 'SPIN_DELTA', 'SPIN_ANGLE', 'SPIN_ANGLE_VEL')
_XML_NUT = ('NUTATION', 'NUTATION_PER', 'NUTATION_PHASE')
_XML_MOM = ('MOMENTUM_ALPHA', 'MOMENTUM_DELTA', 'NUTATION_VEL')


def _xml_row(
    path: Path, state: _Node, at: str, version: float, meta: dict[str, str]
) -> tuple[int, list[float], int]:
    body = state.children[0] if state.children else state
    epoch_node = next((leaf for leaf in body.leaves() if leaf.tag == 'EPOCH'), None)
    if epoch_node is None:
        raise fail(path, state.line, 'attitudeState: EPOCH missing')
    try:
        t = parse_epoch(epoch_node.text)
    except ValueError as exc:
        raise fail(path, epoch_node.line, f'EPOCH: {exc}') from None
    leaves = {leaf.tag: leaf for leaf in body.leaves() if leaf.tag != 'EPOCH'}

    def num(node: _Node) -> float:
        try:
            return float(node.text)
        except ValueError:
            raise fail(
                path, node.line, f'{node.tag}: expected a number, found {node.text!r}'
            ) from None

    def named(names) -> list[float]:
        out = []
        for name in names:
            if name not in leaves:
                raise fail(path, body.line, f'{body.tag}: {name} missing')
            out.append(num(leaves[name]))
        return out

    if at.startswith('QUATERNION'):
        first = scalar_first(version, meta)
        order = ('QC', 'Q1', 'Q2', 'Q3') if first else ('Q1', 'Q2', 'Q3', 'QC')
        row = named(order)
        if at == 'QUATERNION/DERIVATIVE':
            row += named(tuple(f'{k}_DOT' for k in order))
        elif at in ('QUATERNION/RATE', 'QUATERNION/ANGVEL'):
            rates = [c for c in body.leaves() if c.tag not in ('EPOCH', *order)]
            row += [num(c) for c in rates[-3:]]
    elif at.startswith('EULER_ANGLE'):
        groups = [c for c in body.children if c.tag != 'EPOCH']
        row = []
        for g in groups:
            row += [num(c) for c in g.children] if g.children else [num(g)]
    else:
        row = named(_XML_SPIN)
        if at == 'SPIN/NUTATION':
            row += named(_XML_NUT)
        elif at == 'SPIN/NUTATION_MOM':
            row += named(_XML_MOM)
    if len(row) != COLUMNS[at]:
        raise fail(
            path, body.line, f'{body.tag}: expected {COLUMNS[at]} values for {at}, found {len(row)}'
        )
    return t, row, epoch_node.line


def xml_message_header(
    path: Path,
    root: _Node,
    kind: str,
    header_keys: set[str] | frozenset[str],
    *,
    default_version: str | None,
) -> tuple[float, dict[str, str], list[str], _Node]:
    """Check an ADM XML root and read its header.

    Returns:
        The message version, the header keywords (with ``CCSDS_<KIND>_VERS``), the header
        comments and the ``<body>`` node.

    Raises:
        AdmError: For another root element, a version that is not a number, a missing
            ``<header>`` or ``<body>``, or an unknown header element.
    """
    if root.tag != kind:
        raise fail(path, root.line, f'expected an <{kind}> root element, found <{root.tag}>')
    version_text = root.attrs.get('version', default_version)
    try:
        version = float(version_text or '')
    except ValueError:
        raise fail(
            path,
            root.line,
            f'<{kind} version>: expected 1.0 or 2.0, found {version_text!r}',
        ) from None
    header_node, body = root.find('header'), root.find('body')
    if header_node is None or body is None:
        raise fail(path, root.line, 'expected <header> and <body>')
    header = {f'CCSDS_{kind.upper()}_VERS': str(version_text)}
    comments = []
    for c in header_node.children:
        if c.tag == 'COMMENT':
            comments.append(c.text)
        elif c.tag in header_keys:
            header[c.tag] = c.text
        else:
            raise fail(path, c.line, f'header: unexpected <{c.tag}>')
    return version, header, comments, body


def _read_xml(path: Path, text: str) -> Aem:
    root = _parse_xml(path, text)
    version, header, header_comments, body = xml_message_header(
        path, root, 'aem', HEADER_KEYS, default_version=None
    )
    segments = []
    meta_keys = META_KEYS_COMMON | (META_KEYS_V2 if version >= 2.0 else META_KEYS_V1)
    for seg in (c for c in body.children if c.tag == 'segment'):
        mnode, dnode = seg.find('metadata'), seg.find('data')
        if mnode is None or dnode is None:
            raise fail(path, seg.line, 'segment: expected <metadata> and <data>')
        meta, line_of, comments = {}, {}, []
        for c in mnode.children:
            if c.tag == 'COMMENT':
                comments.append(c.text)
            elif c.tag in meta_keys:
                meta[c.tag], line_of[c.tag] = c.text, c.line
            else:
                raise fail(path, c.line, f'metadata: unexpected <{c.tag}> in AEM version {version}')
        _check_metadata(path, line_of, meta, version, mnode.line)
        at = meta['ATTITUDE_TYPE'].upper()
        t_list, rows, row_lines, data_comments = [], [], [], []
        for c in dnode.children:
            if c.tag == 'COMMENT':
                data_comments.append(c.text)
            elif c.tag == 'attitudeState':
                t, row, line = _xml_row(path, c, at, version, meta)
                t_list.append(t)
                rows.append(row)
                row_lines.append(line)
            else:
                raise fail(path, c.line, f'data: unexpected <{c.tag}>')
        segments.append(
            AemSegment(
                version,
                meta,
                comments,
                data_comments,
                np.array(t_list, dtype=np.int64),
                np.array(rows, dtype=np.float64).reshape(-1, COLUMNS[at]),
                np.array(row_lines, dtype=np.int64),
            )
        )
    if not segments:
        raise fail(path, body.line, 'no <segment>')
    return Aem(version, header, header_comments, segments, path)


def read_aem(path: Path | str) -> Aem:
    """Read an AEM (KVN or XML, by content).

    Raises:
        AdmError: Naming the file, the line and what was expected.
    """
    path = Path(path)
    text = read_message_text(path)
    if text.lstrip().startswith('<'):
        return _read_xml(path, text)
    return _read_kvn(path, text)


def _number(x: float) -> str:
    # shortest round-trip text; + 0.0 turns a negative zero into 0.0 (CCSDS readers and people
    # take "-0.0" for a sign that means something)
    return repr(float(x) + 0.0)


def write_aem(aem: Aem, path: Path | str, *, inputs: list[Path | str] | None = None) -> Path:
    """Write an AEM as KVN, in its own version, atomically (exact round trip of values and epochs)."""
    path = Path(path)
    refuse_overwrite_input(path, [p for p in [aem.path, *(inputs or [])] if p is not None])
    out = [f'CCSDS_AEM_VERS = {aem.header.get("CCSDS_AEM_VERS", f"{aem.version:.1f}")}']
    out += [f'COMMENT {c}' for c in aem.header_comments]
    out += [f'{k} = {v}' for k, v in aem.header.items() if k != 'CCSDS_AEM_VERS']
    for seg in aem.segments:
        out += ['', 'META_START']
        out += [f'COMMENT {c}' for c in seg.comments]
        width = max(len(k) for k in seg.metadata)
        out += [f'{k:<{width}} = {v}' for k, v in seg.metadata.items()]
        out += ['META_STOP', '', 'DATA_START']
        out += [f'COMMENT {c}' for c in seg.data_comments]
        for t, row in zip(seg.t_ns, seg.values, strict=True):
            out.append(format_epoch(int(t)) + ' ' + ' '.join(_number(x) for x in row))
        out.append('DATA_STOP')
    with atomic_output(path, 'w') as handle:
        handle.write('\n'.join(out) + '\n')
    return path


def aem_from_attitude(
    t_ns: NDArray[np.int64],
    spacecraft_from_reference: Rotation,
    *,
    time_system: str = 'UTC',
    reference_frame: str = 'EME2000',
    spacecraft_frame: str = 'SC_BODY_1',
    object_name: str = 'SPACECRAFT',
    object_id: str = 'UNKNOWN',
    originator: str = 'marmotte',
    creation_date: str | None = None,
    omega_spacecraft: NDArray[np.float64] | None = None,
    comments: list[str] | None = None,
) -> Aem:
    """An AEM v2 segment of quaternions (and angular velocities) from an attitude series.

    ``t_ns`` are epochs of ``time_system`` (for UTC, the ``ingest`` times themselves). The
    quaternion written is the A→B frame transform from the reference (A) to the spacecraft (B).
    ``object_id`` should be the international designator (``1998-067A``); ``UNKNOWN`` when
    the mission does not say. ``creation_date`` defaults to now (UTC).
    """
    if creation_date is None:
        from datetime import UTC, datetime

        creation_date = datetime.now(UTC).strftime('%Y-%m-%dT%H:%M:%S')
    q = spacecraft_from_reference.inv().as_quat()  # active A_from_B = the CCSDS quaternion
    # one hemisphere, consecutive
    dots = np.einsum('ij,ij->i', q[1:], q[:-1])
    q[1:] *= np.cumprod(np.where(dots < 0, -1.0, 1.0))[:, None]
    values = q + 0.0  # no negative zeros
    at = 'QUATERNION'
    meta = {
        'OBJECT_NAME': object_name,
        'OBJECT_ID': object_id,
        'CENTER_NAME': 'EARTH',
        'REF_FRAME_A': reference_frame,
        'REF_FRAME_B': spacecraft_frame,
        'TIME_SYSTEM': time_system,
        'START_TIME': format_epoch(int(t_ns[0])),
        'STOP_TIME': format_epoch(int(t_ns[-1])),
        'ATTITUDE_TYPE': at,
    }
    if omega_spacecraft is not None:
        at = 'QUATERNION/ANGVEL'
        meta['ATTITUDE_TYPE'] = at
        meta['ANGVEL_FRAME'] = spacecraft_frame
        values = np.concatenate([q, np.degrees(omega_spacecraft)], axis=1)
    meta['INTERPOLATION_METHOD'] = 'HERMITE' if omega_spacecraft is not None else 'LAGRANGE'
    meta['INTERPOLATION_DEGREE'] = '3' if omega_spacecraft is not None else '5'
    seg = AemSegment(2.0, meta, list(comments or []), [], np.asarray(t_ns, dtype=np.int64), values)
    header = {'CCSDS_AEM_VERS': '2.0', 'CREATION_DATE': creation_date, 'ORIGINATOR': originator}
    return Aem(2.0, header, [], [seg])


__all__ = ['Aem', 'AemSegment', 'aem_from_attitude', 'read_aem', 'write_aem']
