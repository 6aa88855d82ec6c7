"""Attitude types of the CCSDS attitude messages: columns, and values → rotation and rate.

Each attitude type has its data columns (in KVN order, degrees and deg/s as the standard
writes them); ``attitude_from_values`` turns rows of them into the spacecraft-from-reference
rotation and the spacecraft's angular velocity relative to the reference, in spacecraft axes
(rad/s; NaN where the type carries no rate). Conventions are those of ``ccsds_kvn`` (frame
transforms, intrinsic Euler sequences), checked against Orekit's parser tests.

Rates: v1 ``EULER_ANGLE/RATE`` and v2 ``EULER_ANGLE/DERIVATIVE`` are derivatives of the Euler
angles (Orekit reads both so); ``QUATERNION/RATE`` (v1, in ``RATE_FRAME``) and the v2 ``ANGVEL``
types (in ``ANGVEL_FRAME``) are angular-velocity components. ``SPIN`` gives the spin axis (α, δ)
and the spin angle: the rotation A→B is the 3-1-3 sequence (α + 90°, 90° − δ, spin angle);
its rate is the spin rate about the spin axis (nutation terms, when given, are kept as data).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from replay.ccsds.kvn import euler_rates_to_omega, euler_sequence, is_spacecraft_frame

#: Data columns of each attitude type (after the epoch).
COLUMNS = {
    'QUATERNION': 4,
    'QUATERNION/DERIVATIVE': 8,
    'QUATERNION/RATE': 7,
    'QUATERNION/ANGVEL': 7,
    'EULER_ANGLE': 3,
    'EULER_ANGLE/RATE': 6,
    'EULER_ANGLE/DERIVATIVE': 6,
    'EULER_ANGLE/ANGVEL': 6,
    'SPIN': 4,
    'SPIN/NUTATION': 7,
    'SPIN/NUTATION_MOM': 7,
}
#: Types of each version.
# (SPIN/NUTATION_MOM is a v2 type that version-1 files use too; Orekit reads it.)
V1_TYPES = {
    'QUATERNION', 'QUATERNION/DERIVATIVE', 'QUATERNION/RATE', 'EULER_ANGLE', 'EULER_ANGLE/RATE',
    'SPIN', 'SPIN/NUTATION', 'SPIN/NUTATION_MOM',
}  # fmt: skip
V2_TYPES = {
    'QUATERNION', 'QUATERNION/DERIVATIVE', 'QUATERNION/ANGVEL', 'EULER_ANGLE',
    'EULER_ANGLE/DERIVATIVE', 'EULER_ANGLE/ANGVEL', 'SPIN', 'SPIN/NUTATION', 'SPIN/NUTATION_MOM',
}  # fmt: skip


def scalar_first(version: float, metadata: dict[str, str]) -> bool:
    """Whether quaternion rows put the scalar first (v1 ``QUATERNION_TYPE = FIRST``; v2 never)."""
    if version >= 2.0:
        return False
    return metadata.get('QUATERNION_TYPE', 'LAST').upper() == 'FIRST'


def _xyzw(q: NDArray[np.float64], first: bool) -> NDArray[np.float64]:
    return q[:, [1, 2, 3, 0]] if first else q


def _quat_product(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    av, aw = a[:, :3], a[:, 3:]
    bv, bw = b[:, :3], b[:, 3:]
    return np.concatenate(
        [aw * bv + bw * av + np.cross(av, bv), aw * bw - np.sum(av * bv, axis=1, keepdims=True)],
        axis=1,
    )


def endpoints(
    metadata: dict[str, str], version: float, prefix: str = 'REF_FRAME'
) -> tuple[str, str, bool]:
    """(frame the rotation starts from, frame it goes to, whether the "to" frame is the spacecraft)."""
    a, b = metadata[f'{prefix}_A'], metadata[f'{prefix}_B']
    direction = metadata.get(
        'ATTITUDE_DIR', metadata.get('Q_DIR', metadata.get('EULER_DIR', 'A2B'))
    ).upper()
    start, end = (a, b) if direction == 'A2B' or version >= 2.0 else (b, a)
    if is_spacecraft_frame(end) or not is_spacecraft_frame(start):
        return start, end, True
    return start, end, False


def attitude_from_values(
    attitude_type: str,
    metadata: dict[str, str],
    values: NDArray[np.float64],
    version: float,
    prefix: str = 'REF_FRAME',
) -> tuple[Rotation, NDArray[np.float64]]:
    """Spacecraft-from-reference rotations (N) and rates (N, 3) rad/s from data rows.

    Args:
        attitude_type: The (upper-case) attitude type.
        metadata: The segment's metadata (frames, direction, sequence, rate frame).
        values: Data rows, (N, COLUMNS[type]).
        version: Message version (1 or 2).
        prefix: The metadata's frame keys (``REF_FRAME`` for AEM).

    Raises:
        ValueError: When a needed keyword is missing or invalid.
    """
    v = np.asarray(values, dtype=np.float64)
    n = v.shape[0]
    _start, end, end_is_sc = endpoints(metadata, version, prefix)
    a_name, b_name = metadata[f'{prefix}_A'], metadata[f'{prefix}_B']
    omega_end = np.full((n, 3), np.nan)  # rate of "end" w.r.t. "start", in "end" axes
    rate_vec: NDArray | None = None  # an angular velocity given in some frame
    rate_frame: str | None = None
    t = attitude_type
    if t.startswith('QUATERNION'):
        first = scalar_first(version, metadata)
        q = _xyzw(v[:, :4], first)
        active = Rotation.from_quat(q)  # = start_from_end as a coordinate transform
        end_from_start = active.inv()
        if t == 'QUATERNION/DERIVATIVE':
            qd = _xyzw(v[:, 4:8], first)
            norm = np.linalg.norm(q, axis=1, keepdims=True)
            p, pd = q / norm, qd / norm
            conj = p * np.array([-1.0, -1.0, -1.0, 1.0])
            omega_end = 2.0 * _quat_product(conj, pd)[:, :3]
        elif t in ('QUATERNION/RATE', 'QUATERNION/ANGVEL'):
            rate_vec = np.radians(v[:, 4:7])
            rate_frame = _rate_frame(metadata, t, a_name, b_name)
    elif t.startswith('EULER_ANGLE'):
        if 'EULER_ROT_SEQ' not in metadata:
            msg = 'EULER_ROT_SEQ: missing (required for Euler angles)'
            raise ValueError(msg)
        seq = euler_sequence(metadata['EULER_ROT_SEQ'])
        angles = np.radians(v[:, :3])
        end_from_start = Rotation.from_euler(seq, angles).inv()
        if t in ('EULER_ANGLE/RATE', 'EULER_ANGLE/DERIVATIVE'):
            omega_end = euler_rates_to_omega(seq, angles, np.radians(v[:, 3:6]))
        elif t == 'EULER_ANGLE/ANGVEL':
            rate_vec = np.radians(v[:, 3:6])
            rate_frame = _rate_frame(metadata, t, a_name, b_name)
    elif t.startswith('SPIN'):
        alpha, delta, phi = (np.radians(v[:, k]) for k in range(3))
        end_from_start = Rotation.from_euler(
            'ZXZ', np.column_stack([alpha + np.pi / 2, np.pi / 2 - delta, phi])
        ).inv()
        omega_end = np.column_stack([np.zeros(n), np.zeros(n), np.radians(v[:, 3])])
    else:
        msg = f'ATTITUDE_TYPE: expected one of {", ".join(sorted(COLUMNS))}, found {t!r}'
        raise ValueError(msg)
    if rate_vec is not None:
        # angular velocity given in a named frame: express it in "end" axes
        omega_end = rate_vec if rate_frame in (end, 'END') else end_from_start.apply(rate_vec)
    if end_is_sc:
        return end_from_start, omega_end
    # the spacecraft is the start frame: invert, and the rate of start w.r.t. end in start axes
    return end_from_start.inv(), -end_from_start.inv().apply(omega_end)


def _rate_frame(metadata: dict[str, str], attitude_type: str, a_name: str, b_name: str) -> str:
    if attitude_type.endswith('ANGVEL'):
        key = 'ANGVEL_FRAME'
        frame = metadata.get(key)
        if frame is None:
            msg = f'{key}: missing (required for {attitude_type})'
            raise ValueError(msg)
        return frame
    key = 'RATE_FRAME'
    frame = metadata.get(key, 'REF_FRAME_B').upper()
    if frame.endswith('_A'):
        return a_name
    if frame.endswith('_B'):
        return b_name
    msg = f'{key}: expected REF_FRAME_A or REF_FRAME_B, found {frame!r}'
    raise ValueError(msg)


__all__ = ['COLUMNS', 'V1_TYPES', 'V2_TYPES', 'attitude_from_values', 'endpoints', 'scalar_first']
