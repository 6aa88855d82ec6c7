"""Classical attitude solvers on vector measurements, vectorized over epochs.

Each solver finds ``body_from_ref``: the rotation taking reference-frame vectors (catalogue
stars, the Sun and magnetic field from models, in GCRF say) to the body-frame vectors the
sensors measured, ``b_i ≈ body_from_ref.apply(r_i)``. That is scipy's
``Rotation.align_vectors(b, r)``.

- ``triad``: two vectors, the first matched exactly (Black's TRIAD).
- ``svd_wahba``: the optimal solution of Wahba's problem, min Σ w_i |b_i − R r_i|², by
  singular value decomposition of the attitude profile matrix (Markley 1988).
- ``quest``: Shuster's QUEST: Newton iteration on the characteristic equation of Davenport's
  K matrix from λ0 = Σ w_i, then the optimal quaternion in closed form.
- ``shuster_covariance``: the attitude error covariance for unit vectors with isotropic noise
  σ_i, P = (Σ σ_i⁻² (I − b_i b_iᵀ))⁻¹ (rad², body frame, small rotation-vector errors).

Inputs are (N, M, 3) arrays (N epochs, M vectors) or (M, 3) for one epoch. Weights follow the
usual choice w_i = σ_i⁻².

References:
    Shuster & Oh, Three-axis attitude determination from vector observations, J. Guidance
    4(1), 1981; Markley, Attitude determination using vector observations and the singular
    value decomposition, J. Astronaut. Sci. 36(3), 1988.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation


def _batch(v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 2:
        a = a[None]
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _weights(weights: ArrayLike | None, shape: tuple[int, int]) -> NDArray[np.float64]:
    if weights is None:
        return np.ones(shape)
    return np.broadcast_to(np.asarray(weights, dtype=np.float64), shape)


def triad(b1: ArrayLike, b2: ArrayLike, r1: ArrayLike, r2: ArrayLike) -> Rotation:
    """TRIAD: ``body_from_ref`` matching b1 ↔ r1 exactly and b2 ↔ r2 as well as possible.

    Args:
        b1: First body-frame unit vectors, (N, 3) (the more accurate measurement).
        b2: Second body-frame vectors, (N, 3).
        r1: Reference vectors of the first, (N, 3).
        r2: Reference vectors of the second, (N, 3).

    Returns:
        ``body_from_ref``, (N,).

    Raises:
        ValueError: If a pair of vectors is parallel (TRIAD needs two directions).
    """

    def frame(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        t1 = u / np.linalg.norm(u, axis=-1, keepdims=True)
        t2 = np.cross(t1, v)
        norm = np.linalg.norm(t2, axis=-1, keepdims=True)
        if np.any(norm < 1e-12):
            msg = 'TRIAD: expected two non-parallel vectors, found a parallel pair'
            raise ValueError(msg)
        t2 = t2 / norm
        return np.stack([t1, t2, np.cross(t1, t2)], axis=-1)  # columns

    mb = frame(np.atleast_2d(np.asarray(b1, float)), np.atleast_2d(np.asarray(b2, float)))
    mr = frame(np.atleast_2d(np.asarray(r1, float)), np.atleast_2d(np.asarray(r2, float)))
    return Rotation.from_matrix(mb @ np.transpose(mr, (0, 2, 1)))


def attitude_profile(
    b: ArrayLike, r: ArrayLike, weights: ArrayLike | None = None
) -> NDArray[np.float64]:
    """B = Σ w_i b_i r_iᵀ, (N, 3, 3)."""
    bb, rr = _batch(b), _batch(r)
    w = _weights(weights, bb.shape[:2])
    return np.einsum('nm,nmi,nmj->nij', w, bb, rr)


def svd_wahba(b: ArrayLike, r: ArrayLike, weights: ArrayLike | None = None) -> Rotation:
    """The optimal ``body_from_ref`` by SVD of the attitude profile matrix, (N,)."""
    u, _, vt = np.linalg.svd(attitude_profile(b, r, weights))
    d = np.linalg.det(u) * np.linalg.det(vt)
    diag = np.ones((d.size, 3))
    diag[:, 2] = d
    return Rotation.from_matrix(u @ (diag[:, :, None] * vt))


def quest(
    b: ArrayLike, r: ArrayLike, weights: ArrayLike | None = None, *, iterations: int = 8
) -> Rotation:
    """Shuster's QUEST estimate of ``body_from_ref``, (N,).

    The largest eigenvalue of Davenport's K is found by Newton iteration on its characteristic
    polynomial from λ0 = Σ w_i (exact in a handful of steps for consistent data); the
    quaternion follows from Gibbs' vector ((λ + σ) I − S)⁻¹ z. A rotation near π (where the
    Gibbs vector blows up) is handled by solving in a frame turned by π about the reference
    axis with the largest residual, as Shuster's method of sequential rotations does.
    """
    bb, rr = _batch(b), _batch(r)
    w = _weights(weights, bb.shape[:2])
    out = _quest_once(bb, rr, w, iterations)
    bad = np.abs(out.as_quat()[:, 3]) < 0.1
    if not bad.any():
        return out
    # Method of sequential rotations: solve again with the reference frame turned by π about
    # each axis (r' = T r, so body_from_ref = body_from_ref' · T) and keep the best-conditioned.
    q = out.as_quat()
    best_w = np.abs(q[bad, 3])
    for axis in np.eye(3):
        turn = Rotation.from_rotvec(np.pi * axis)
        turned = turn.apply(rr[bad].reshape(-1, 3)).reshape(rr[bad].shape)
        alt = _quest_once(bb[bad], turned, w[bad], iterations)
        better = np.abs(alt.as_quat()[:, 3]) > best_w
        if not better.any():  # (an empty Rotation is an error before scipy 1.15)
            continue
        rows = np.flatnonzero(bad)[better]
        q[rows] = (alt[better] * turn).as_quat()
        best_w = np.where(better, np.abs(alt.as_quat()[:, 3]), best_w)
    return Rotation.from_quat(q)


def _quest_once(
    bb: NDArray[np.float64], rr: NDArray[np.float64], w: NDArray[np.float64], iterations: int
) -> Rotation:
    big_b = np.einsum('nm,nmi,nmj->nij', w, bb, rr)
    s = big_b + np.transpose(big_b, (0, 2, 1))
    sigma = np.trace(big_b, axis1=1, axis2=2)
    z = np.stack(
        [
            big_b[:, 1, 2] - big_b[:, 2, 1],
            big_b[:, 2, 0] - big_b[:, 0, 2],
            big_b[:, 0, 1] - big_b[:, 1, 0],
        ],
        axis=1,
    )
    # Characteristic polynomial of K in Shuster's form.
    adj_s = _adjugate(s)
    kappa = np.trace(adj_s, axis1=1, axis2=2)
    delta = np.linalg.det(s)
    a = sigma**2 - kappa
    bcoef = sigma**2 + np.einsum('ni,ni->n', z, z)
    c = delta + np.einsum('ni,nij,nj->n', z, s, z)
    d = np.einsum('ni,nij,njk,nk->n', z, s, s, z)
    lam = w.sum(axis=1)
    for _ in range(iterations):
        f = lam**4 - (a + bcoef) * lam**2 - c * lam + (a * bcoef + c * sigma - d)
        fp = 4 * lam**3 - 2 * (a + bcoef) * lam - c
        lam = lam - f / fp
    m = (lam + sigma)[:, None, None] * np.eye(3) - s
    gibbs = np.linalg.solve(m, z[:, :, None])[:, :, 0]
    # Gibbs vector of body_from_ref in Shuster's convention (attitude matrix A with b = A r):
    # q = (g, 1)/sqrt(1 + g²) with A = (q4² − |q|²) I + 2 q qᵀ − 2 q4 [q×]; that is the
    # passive form, i.e. scipy's active rotation of the conjugate.
    q = np.concatenate([gibbs, np.ones((gibbs.shape[0], 1))], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Rotation.from_quat(q * np.array([-1.0, -1.0, -1.0, 1.0]))


def _adjugate(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Adjugate of symmetric 3×3 matrices, (N, 3, 3) (defined even when singular)."""
    a = m
    adj = np.empty_like(a)
    adj[:, 0, 0] = a[:, 1, 1] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 1]
    adj[:, 0, 1] = a[:, 0, 2] * a[:, 2, 1] - a[:, 0, 1] * a[:, 2, 2]
    adj[:, 0, 2] = a[:, 0, 1] * a[:, 1, 2] - a[:, 0, 2] * a[:, 1, 1]
    adj[:, 1, 0] = a[:, 1, 2] * a[:, 2, 0] - a[:, 1, 0] * a[:, 2, 2]
    adj[:, 1, 1] = a[:, 0, 0] * a[:, 2, 2] - a[:, 0, 2] * a[:, 2, 0]
    adj[:, 1, 2] = a[:, 0, 2] * a[:, 1, 0] - a[:, 0, 0] * a[:, 1, 2]
    adj[:, 2, 0] = a[:, 1, 0] * a[:, 2, 1] - a[:, 1, 1] * a[:, 2, 0]
    adj[:, 2, 1] = a[:, 0, 1] * a[:, 2, 0] - a[:, 0, 0] * a[:, 2, 1]
    adj[:, 2, 2] = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    return adj


def shuster_covariance(b: ArrayLike, sigma_rad: ArrayLike) -> NDArray[np.float64]:
    """Attitude error covariance (rad², body frame) for unit vectors with noise σ_i, (N, 3, 3).

    The error is the small rotation vector δθ with ``body_true = exp(δθ) · body_estimated``;
    P = (Σ σ_i⁻² (I − b_i b_iᵀ))⁻¹ (Shuster & Oh 1981, for the optimal weights w_i = σ_i⁻²).
    """
    bb = _batch(b)
    s = np.broadcast_to(np.asarray(sigma_rad, dtype=np.float64), bb.shape[:2])
    info = np.einsum('nm,nmij->nij', s**-2, np.eye(3) - np.einsum('nmi,nmj->nmij', bb, bb))
    return np.linalg.inv(info)


__all__ = ['attitude_profile', 'quest', 'shuster_covariance', 'svd_wahba', 'triad']
