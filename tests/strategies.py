"""Hypothesis strategies: rotations, unit vectors, seeds for vectorized random geometries."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

seeds = st.integers(0, 2**32 - 1)


def random_rotations(seed: int, n: int) -> Rotation:
    """n uniform rotations (normalized Gaussian 4-vectors)."""
    return Rotation.random(n, random_state=np.random.default_rng(seed))


def random_units(seed: int, n: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)
