"""The resolver's solutions against an independent dense scan, for every law type, with sectors.

The scan does not use ``families``, ``zeros`` nor ``scan_kernel``: two geometric setpoints are
walked by the first target's body image around its cone (ψ), the second's image from the two
cones' intersection (two branches), the attitude by TRIAD; two rate setpoints by the line of
rotation vectors meeting them (numpy's least squares and its null direction), the attitude by
scipy's rotation-vector exponential; three rates by a linear solve. The third setpoint's error
(scipy's rotations) is sampled densely, each sign change of a continuous piece bisected to a
root. Every root in every half-plane must be a resolver candidate (1e-6 rad), and the counts
must agree, wherever the sector-bearing setpoint stands.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from scipy.spatial.transform import Rotation

from reconstruct.resolver import Geometric, Kinematic, ThreeSetpointResolver
from tests.reconstruct.test_resolver import THR, _case, _unit
from tests.reconstruct.test_resolver_precision import ConeOracle
from tests.strategies import seeds

RESOLVER = ThreeSetpointResolver()
OMEGA_MAX = 0.4  # the resolver's default bound on |Ω|, rad/s


def _pair_attitudes(s1: Geometric, s2: Geometric, psi: np.ndarray, sign: float):
    """Attitudes (K, 3, 3) with v1 on cone 1 at phase ψ and v2 on cone 2, one branch; NaN off it."""
    return ConeOracle(s1, s2, s1).attitude(psi, sign)


def _rate_attitudes(k1: Kinematic, k2: Kinematic, prev, t: np.ndarray):
    """Attitudes after the step for Ω on the line meeting both rates, |Ω| ≤ ω_max; NaN beyond."""
    a = np.array([k1.axis_body, k2.axis_body])
    omega0 = np.linalg.lstsq(a, np.array([k1.rate, k2.rate]), rcond=None)[0]
    null = np.linalg.svd(a)[2][2]
    omega = omega0 + t[:, None] * null
    out = (Rotation.from_rotvec(-omega * prev.h) * prev.body_from_gcrf).as_matrix()
    out[np.linalg.norm(omega, axis=1) > OMEGA_MAX] = np.nan
    return out


def _error(third, prev, m: np.ndarray) -> np.ndarray:
    """The third setpoint's error at attitudes m (K, 3, 3), by scipy's rotations."""
    ok = np.isfinite(m).all(axis=(1, 2))
    out = np.full(len(m), np.nan)
    att = Rotation.from_matrix(m[ok])
    if isinstance(third, Geometric):
        c = np.clip(att.apply(third.target_gcrf) @ third.axis_body, -1, 1)
        out[ok] = np.arccos(c) - third.half_angle
    else:
        omega = (prev.body_from_gcrf * att.inv()).as_rotvec() / prev.h
        out[ok] = omega @ third.axis_body - third.rate
    return out


def _dense_roots(walk, third, prev, lo: float, hi: float, n: int = 40_000) -> list[np.ndarray]:
    """Attitudes at every root of the third's error along ``walk`` on [lo, hi], by bisection."""
    x = np.linspace(lo, hi, n)
    m = walk(x)
    g = _error(third, prev, m)
    # a crossing inside one piece of a branch (where the walk is continuous)
    cross = np.isfinite(g[:-1]) & np.isfinite(g[1:]) & (np.sign(g[:-1]) != np.sign(g[1:]))
    if isinstance(third, Kinematic):
        # not the rotation vector's jump where the step's rotation passes through π
        ok = np.isfinite(m).all(axis=(1, 2))
        rv = np.full((len(m), 3), np.nan)
        rv[ok] = (prev.body_from_gcrf * Rotation.from_matrix(m[ok]).inv()).as_rotvec()
        cross &= np.linalg.norm(rv[1:] - rv[:-1], axis=1) < 1.0

    def err(p: float) -> float:
        return _error(third, prev, walk(np.array([p])))[0]

    return [walk(np.array([_bisect(err, x[k], x[k + 1], g[k])]))[0] for k in np.flatnonzero(cross)]


def _bisect(fun, a: float, b: float, ga: float) -> float:
    """A sign change of fun on [a, b] (fun(a) = ga), to the abscissa's rounding."""
    for _ in range(80):
        mid = 0.5 * (a + b)
        gm = fun(mid)
        if not np.isfinite(gm) or mid in (a, b):
            break
        a, b, ga = (mid, b, gm) if np.sign(gm) == np.sign(ga) else (a, mid, ga)
    return 0.5 * (a + b)


def _junction_roots(s1, s2, third, prev, n: int = 40_000) -> list[np.ndarray]:
    """Roots between a branch's last sample and the point where the two branches join.

    There the two branches meet (the cones' intersection is one point): a sign change of the
    error between branch +1's last sample, the junction and branch −1's last sample is a root
    on one of them, within one step of the junction.
    """
    x = np.linspace(0, 2 * np.pi, n)
    on = np.isfinite(_pair_attitudes(s1, s2, x, 1.0)).all(axis=(1, 2))
    roots = []
    for k in np.flatnonzero(on[:-1] != on[1:]):
        inside, outside = (x[k], x[k + 1]) if on[k] else (x[k + 1], x[k])

        def defined(p: float) -> float:
            return 1.0 if np.isfinite(_pair_attitudes(s1, s2, np.array([p]), 1.0)).all() else -1.0

        edge = inside
        lo, hi = inside, outside
        for _ in range(80):  # the junction, to rounding
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if defined(mid) > 0 else (lo, mid)
        joint = lo
        g_joint = _error(third, prev, _pair_attitudes(s1, s2, np.array([joint]), 1.0))[0]
        for sign in (1.0, -1.0):

            def err(p: float, s: float = sign) -> float:
                return _error(third, prev, _pair_attitudes(s1, s2, np.array([p]), s))[0]

            g_edge = err(edge)
            if np.isfinite(g_edge) and np.sign(g_edge) != np.sign(g_joint):
                p = _bisect(err, edge, joint, g_edge)
                roots.append(_pair_attitudes(s1, s2, np.array([p]), sign)[0])
    return roots


def _dense_solutions(sps, prev) -> list[np.ndarray]:
    """Every dense root, one per attitude (a root where the two branches join is on both)."""
    out: list[np.ndarray] = []
    for m in _dense_walks(sps, prev):
        if all(Rotation.from_matrix(m @ k.T).magnitude() > 1e-7 for k in out):
            out.append(m)
    return out


def _dense_walks(sps, prev) -> list[np.ndarray]:
    geo = [s for s in sps if isinstance(s, Geometric)]
    kin = [s for s in sps if isinstance(s, Kinematic)]
    if len(geo) >= 2:
        third = (geo[2:] + kin)[0]
        return [
            r
            for sign in (1.0, -1.0)
            for r in _dense_roots(
                lambda p, s=sign: _pair_attitudes(geo[0], geo[1], p, s), third, prev, 0, 2 * np.pi
            )
        ] + _junction_roots(geo[0], geo[1], third, prev)
    if len(kin) == 3:
        a = np.array([k.axis_body for k in kin])
        omega = np.linalg.solve(a, np.array([k.rate for k in kin]))
        if np.linalg.norm(omega) > OMEGA_MAX:
            return []
        return [(Rotation.from_rotvec(-omega * prev.h) * prev.body_from_gcrf).as_matrix()]
    span = OMEGA_MAX
    return _dense_roots(
        lambda t: _rate_attitudes(kin[0], kin[1], prev, t), geo[0], prev, -span, span
    )


def _with_sector(sps, position: int, seed: int):
    """The triple with a half-plane on setpoint ``position`` (a plane through its cone's axis)."""
    sp = sps[position]
    side = np.cross(sp.axis_body, _unit(np.random.default_rng(seed + 7)))
    side /= np.linalg.norm(side)
    sectored = Geometric(sp.target_gcrf, sp.axis_body, sp.half_angle, THR, None, side)
    return [*sps[:position], sectored, *sps[position + 1 :]]


def _in_sectors(sps, m: np.ndarray) -> bool | None:
    """Whether m puts every target in its half-plane (None: within 1e-7 of a boundary)."""
    inside = True
    for sp in sps:
        if isinstance(sp, Geometric) and sp.sector_body is not None:
            side = float((m @ sp.target_gcrf) @ sp.sector_body)
            if abs(side) < 1e-7:
                return None
            inside &= side > 0
    return inside


LAWS = ['GGG', 'GGK', 'GKG', 'KGG', 'GKK', 'KGK', 'KKG', 'KKK']
#: every law, without a half-plane and with one on each geometric setpoint in turn
CASES = [(k, None) for k in LAWS] + [(k, p) for k in LAWS for p in range(3) if k[p] == 'G']


@pytest.mark.parametrize(('kinds', 'position'), CASES)
@settings(max_examples=6, deadline=None)
@given(seed=seeds)
def test_the_solutions_are_the_dense_scans(kinds: str, position: int | None, seed: int):
    _, sps, prev = _case(seed, kinds)
    prev = prev if 'K' in kinds else None
    if position is not None:
        sps = _with_sector(sps, position, seed)
    sol = RESOLVER.solve(sps, prev)
    found = [c.as_matrix() for c in sol.candidates]
    dense = _dense_solutions(sps, prev)
    sides = [_in_sectors(sps, m) for m in dense]
    if prev is not None:
        # the extrapolation shortcut answers with one attitude without a scan
        ext = (Rotation.from_rotvec(-prev.omega_body * prev.h) * prev.body_from_gcrf).as_matrix()
        # (one solution among possibly several: not what this test is about)
        assume(not (len(found) == 1 and Rotation.from_matrix(found[0] @ ext.T).magnitude() < 1e-12))
    expected = [m for m, s in zip(dense, sides, strict=True) if s]
    boundary = sum(s is None for s in sides)
    # roots closer than the polish's reach (1e-4 rad) are a near-tangency: annex H may report
    # the pair as one double zero (its extremum within the threshold of zero)
    near = [
        sum(Rotation.from_matrix(m @ k.T).magnitude() < 1e-4 for k in expected) > 1
        for m in expected
    ]
    for m, close in zip(expected, near, strict=True):
        gap = min(Rotation.from_matrix(m @ c.T).magnitude() for c in found)
        # (a root at a junction is located to √(rounding) there: the attitude goes as √ψ)
        assert gap < (1e-4 if close else 1e-6)
    paired = sum(near) // 2
    assert len(expected) - paired <= len(found) <= len(expected) + boundary
    for c in found:
        assert _in_sectors(sps, c) is not False
