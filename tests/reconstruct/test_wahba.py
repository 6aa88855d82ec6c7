"""Classical solvers against scipy's align_vectors, and Shuster's covariance against Monte Carlo."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from scipy.spatial.transform import Rotation

from reconstruct.wahba import quest, shuster_covariance, svd_wahba, triad
from tests.strategies import random_rotations, random_units, seeds


def _case(seed: int, n: int = 50, m: int = 4, noise: float = 1e-3):
    rng = np.random.default_rng(seed)
    truth = random_rotations(seed, n)
    r = rng.normal(size=(n, m, 3))
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    b = np.stack([truth.apply(r[:, k]) for k in range(m)], axis=1)
    b = b + rng.normal(scale=noise, size=b.shape)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    w = rng.uniform(0.5, 2.0, size=m)
    return truth, b, r, w


def _align(b, r, w):
    return Rotation.concatenate(
        [Rotation.align_vectors(b[i], r[i], weights=w)[0] for i in range(b.shape[0])]
    )


@given(seeds)
def test_svd_and_quest_equal_align_vectors(seed: int):
    _, b, r, w = _case(seed)
    ref = _align(b, r, w)
    assert (svd_wahba(b, r, w) * ref.inv()).magnitude().max() < 1e-12
    assert (quest(b, r, w) * ref.inv()).magnitude().max() < 1e-12


def test_quest_near_a_half_turn():
    # Rotations by almost π: Gibbs' vector blows up; sequential rotations keep QUEST exact.
    axes = random_units(3, 20)
    truth = Rotation.from_rotvec(axes * (np.pi - 1e-6))
    r = np.random.default_rng(4).normal(size=(20, 3, 3))
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    b = np.stack([truth.apply(r[:, k]) for k in range(3)], axis=1)
    assert (quest(b, r) * truth.inv()).magnitude().max() < 1e-10


@given(seeds)
def test_triad_equals_align_vectors_with_an_infinite_first_weight(seed: int):
    _, b, r, _ = _case(seed, m=2)
    # TRIAD's second axis is ill-conditioned for nearly parallel pairs: keep pairs 10° apart.
    keep = np.abs(np.einsum('ni,ni->n', r[:, 0], r[:, 1])) < np.cos(np.radians(10))
    b, r = b[keep], r[keep]
    ref = Rotation.concatenate(
        [Rotation.align_vectors(b[i], r[i], weights=[np.inf, 1.0])[0] for i in range(b.shape[0])]
    )
    assert (triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1]) * ref.inv()).magnitude().max() < 1e-12


def test_shuster_covariance_matches_monte_carlo_within_10_percent():
    rng = np.random.default_rng(11)
    truth = Rotation.from_rotvec([0.3, -0.2, 1.0])
    r = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.2], [0.3, -0.4, 0.9]])
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    sigma = np.array([1e-3, 2e-3, 5e-4])
    trials = 4000
    b_true = truth.apply(r)
    noise = rng.normal(size=(trials, 3, 3))
    # Isotropic noise perpendicular to each true vector (unit vectors stay unit to first order).
    noise -= np.einsum('tmi,mi->tm', noise, b_true)[:, :, None] * b_true[None]
    b = b_true[None] + sigma[None, :, None] * noise
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    est = svd_wahba(b, np.broadcast_to(r, b.shape), sigma**-2)
    # Error as a small rotation vector in the body frame: body_true = exp(δθ) · body_est.
    err = (Rotation.concatenate([truth] * trials) * est.inv()).as_rotvec()
    mc = np.cov(err.T)
    p = shuster_covariance(b_true[None], sigma)[0]
    np.testing.assert_allclose(np.diag(mc), np.diag(p), rtol=0.10)
    assert np.abs(mc - p).max() < 0.1 * np.abs(p).max()
