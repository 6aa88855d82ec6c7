"""Boundary conversions between MARMOTTES's attitude quaternion and scipy rotations.

MARMOTTES's attitude quaternion Q = (q0, q1, q2, q3) is scalar-first and maps inertial
coordinates to satellite coordinates through v = Q* (0, u) Q (annex A), which is the conjugate
of the usual active convention. In scipy terms ``body_from_inertial`` is therefore
``Rotation.from_quat((q0, -q1, -q2, -q3), scalar_first=True)``: a reorder *and* a conjugation.
Inside marmotte attitudes are ``Rotation`` objects named ``body_from_<frame>``; raw arrays of
quaternions are scalar-last (x, y, z, w).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def rotation_from_marmottes(q_wxyz: ArrayLike) -> Rotation:
    """Turn MARMOTTES attitude quaternions into ``body_from_inertial`` rotations.

    Args:
        q_wxyz: MARMOTTES quaternions (q0, q1, q2, q3), scalar first, shape (4,) or (N, 4).

    Returns:
        ``body_from_inertial``: ``.apply(u_inertial)`` gives satellite coordinates.
    """
    q = np.asarray(q_wxyz, dtype=np.float64)
    return Rotation.from_quat(q * _CONJ, scalar_first=True)


def marmottes_from_rotation(body_from_inertial: Rotation) -> NDArray[np.float64]:
    """Turn ``body_from_inertial`` rotations into MARMOTTES quaternions (q0, q1, q2, q3), q0 ≥ 0."""
    q = body_from_inertial.as_quat(canonical=True, scalar_first=True) * _CONJ
    return q


def make_continuous(quats_xyzw: ArrayLike) -> NDArray[np.float64]:
    """Flip signs so consecutive quaternions lie in one hemisphere (q_i · q_{i-1} ≥ 0).

    Args:
        quats_xyzw: Quaternions, scalar last, shape (N, 4).

    Returns:
        The same rotations, shape (N, 4), with no sign jump between rows.
    """
    q = np.array(quats_xyzw, dtype=np.float64, copy=True)
    if q.shape[0] < 2:
        return q
    dots = np.einsum('ij,ij->i', q[1:], q[:-1])
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0))
    q[1:] *= flips[:, None]
    return q


__all__ = ['make_continuous', 'marmottes_from_rotation', 'rotation_from_marmottes']
