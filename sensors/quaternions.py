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


def cross3(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """A ∧ b over the last axis of (..., 3) arrays (np.cross without its axis bookkeeping)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def compose_xyzw(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternion arrays of ``a * b`` (b first, then a), as scipy composes; (N, 4) scalar last.

    The Hamilton product, written out so that hot loops avoid building ``Rotation`` objects.
    """
    av, aw = a[..., :3], a[..., 3:]
    bv, bw = b[..., :3], b[..., 3:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + cross3(av, bv)
    return np.concatenate([v, w], axis=-1)


def rotate_xyzw(q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Rotation.from_quat(q).apply(v)`` for (N, 4) unit quaternions and (N, 3) vectors."""
    qv, qw = q[..., :3], q[..., 3:]
    t = 2.0 * cross3(qv, v)
    return v + qw * t + cross3(qv, t)


def xyzw_from_rotvec(rv: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (N, 4) of rotation vectors (N, 3) (radians), accurate near zero."""
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    half = 0.5 * angle
    small = angle < 1e-6
    k = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([rv * k, np.cos(half)], axis=-1)


def xyzw_from_matrix(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (N, 4), scalar last, of rotation matrices (N, 3, 3).

    Shepperd's method: the largest of w², x², y², z² is chosen per row, so no branch divides
    by a small number.

    The matrix is that of ``Rotation.from_matrix``: ``from_quat(q).as_matrix() == m``.
    """
    m = np.asarray(m, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    k = np.argmax(np.stack([m00, m11, m22, trace], axis=-1), axis=-1)
    a = m[..., 2, 1] - m[..., 1, 2]
    b = m[..., 0, 2] - m[..., 2, 0]
    c = m[..., 1, 0] - m[..., 0, 1]
    d = m[..., 0, 1] + m[..., 1, 0]
    e = m[..., 0, 2] + m[..., 2, 0]
    f = m[..., 1, 2] + m[..., 2, 1]
    # 4 × the largest component, per row, from the diagonal
    big = 2.0 * np.sqrt(
        np.maximum(
            1.0 + np.choose(k, [m00 - m11 - m22, m11 - m00 - m22, m22 - m00 - m11, trace]), 0.0
        )
    )
    inv = 1.0 / big
    x = np.choose(k, [big * 0.25, d * inv, e * inv, a * inv])
    y = np.choose(k, [d * inv, big * 0.25, f * inv, b * inv])
    z = np.choose(k, [e * inv, f * inv, big * 0.25, c * inv])
    w = np.choose(k, [a * inv, b * inv, c * inv, big * 0.25])
    q = np.stack([x, y, z, w], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotvec_from_xyzw(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors (N, 3) of unit quaternions (N, 4): the minimal rotation (angle ≤ π)."""
    q = np.where(q[..., 3:] < 0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:])
    k = np.where(
        s < 1e-12, 2.0 / np.maximum(q[..., 3:], 1e-300), angle / np.where(s < 1e-12, 1.0, s)
    )
    return q[..., :3] * k


__all__ = [
    'compose_xyzw',
    'cross3',
    'make_continuous',
    'marmottes_from_rotation',
    'rotate_xyzw',
    'rotation_from_marmottes',
    'rotvec_from_xyzw',
    'xyzw_from_matrix',
    'xyzw_from_rotvec',
]
