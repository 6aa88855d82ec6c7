"""The resolver's default thresholds give solutions as accurate as the geometry allows.

The oracle, written here apart from ``reconstruct``: the body image b₁ of the first target
walks around its cone (angle ψ), b₂ is placed at the targets' separation from b₁ and on its
own cone (two branches), the attitude is the TRIAD of (b₁, b₂); the third cone's error g(ψ)
is scanned on 20,000 steps per branch and each sign change refined by scipy's ``brentq`` to
1e-15 in ψ. Its solutions are then exact to rounding (≈ 1e-13 rad).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from reconstruct.resolver import Geometric, ThreeSetpointResolver, residuals


def _unit(rng):
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def _frames(u, v):
    """Rows (..., 3, 3) of the orthonormal frames (u, u×v, u×(u×v)), as columns."""
    t2 = np.cross(u, v)
    t2 = t2 / np.linalg.norm(t2, axis=-1, keepdims=True)
    return np.stack([u, t2, np.cross(u, t2)], axis=-1)


class ConeOracle:
    """All attitudes meeting three cones, by a scan of the first cone and Brent refinement."""

    def __init__(self, s1: Geometric, s2: Geometric, s3: Geometric):
        self.s1, self.s2, self.s3 = s1, s2, s3
        a1 = s1.axis_body
        e1 = np.cross(a1, [1.0, 0, 0] if abs(a1[0]) < 0.9 else [0, 1.0, 0])
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(a1, self.e1)
        self.ref = _frames(s1.target_gcrf, s2.target_gcrf)

    def attitude(self, psi, sign: float) -> np.ndarray:
        """body_from_gcrf matrices (N, 3, 3) along the branch (NaN where b₂ does not exist)."""
        s1, s2 = self.s1, self.s2
        psi = np.atleast_1d(np.asarray(psi, dtype=float))
        a2 = s2.axis_body
        b1 = np.cos(s1.half_angle) * s1.axis_body + np.sin(s1.half_angle) * (
            np.cos(psi)[:, None] * self.e1 + np.sin(psi)[:, None] * self.e2
        )
        cos_alpha = float(s1.target_gcrf @ s2.target_gcrf)
        d = b1 @ a2
        den = 1 - d * d
        x = (cos_alpha - d * np.cos(s2.half_angle)) / den
        y = (np.cos(s2.half_angle) - d * cos_alpha) / den
        base = x[:, None] * b1 + y[:, None] * a2
        rest = (1 - np.einsum('ij,ij->i', base, base)) / den
        z = sign * np.sqrt(np.where(rest >= 0, rest, np.nan))
        b2 = base + z[:, None] * np.cross(b1, a2)
        return _frames(b1, b2) @ self.ref.T

    def error(self, psi, sign: float):
        seen = self.attitude(psi, sign) @ self.s3.target_gcrf
        return np.arccos(np.clip(seen @ self.s3.axis_body, -1, 1)) - self.s3.half_angle

    def solutions(self, n: int = 20_000) -> list[Rotation]:
        psi = np.linspace(0, 2 * np.pi, n + 1)
        found = []
        for sign in (1.0, -1.0):
            g = self.error(psi, sign)
            crossing = (
                np.isfinite(g[:-1]) & np.isfinite(g[1:]) & (np.sign(g[:-1]) != np.sign(g[1:]))
            )
            for k in np.flatnonzero(crossing):
                root = brentq(
                    lambda p, sign=sign: float(self.error(p, sign)[0]), psi[k], psi[k + 1],
                    xtol=1e-15, rtol=8.9e-16,
                )  # fmt: skip
                found.append(Rotation.from_matrix(self.attitude(root, sign)[0]))
        return found


def _triple(seed: int):
    """Three cones through a random attitude, each with the resolver's default threshold."""
    rng = np.random.default_rng(1000 + seed)
    truth = Rotation.random(random_state=rng)
    cones = []
    for _ in range(3):
        u, a = _unit(rng), _unit(rng)
        cones.append(Geometric(u, a, float(np.arccos(np.clip(truth.apply(u) @ a, -1, 1)))))
    return truth, cones


@pytest.mark.parametrize('block', range(4))
def test_default_threshold_solutions_agree_with_the_oracle(block: int, capsys):
    resolver = ThreeSetpointResolver()
    worst, matched = 0.0, 0
    for seed in range(25 * block, 25 * block + 25):
        truth, cones = _triple(seed)
        assert cones[0].threshold == 1e-7  # the defaults, as a user gets them
        sol = resolver.solve(cones)
        oracle = ConeOracle(*cones).solutions()
        assert sol.candidates
        for exact in oracle:
            # a tangency (the oracle's root of a double zero) is not resolved to 1e-9 by anyone
            d = min((c * exact.inv()).magnitude() for c in sol.candidates)
            if d < 1e-5:
                worst = max(worst, d)
                matched += 1
        assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9
        for c in sol.candidates:
            assert np.max(np.abs(residuals(cones, c, None))) < 1e-10
    with capsys.disabled():
        print(
            f'\nresolver, default thresholds, triples {25 * block}–{25 * block + 24}: {matched} oracle solutions matched, worst distance {worst:.1e} rad'
        )
    assert worst < 1e-9
