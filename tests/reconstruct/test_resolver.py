"""The three-setpoint resolution: every law type, singular models, counts against a dense scan."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from reconstruct.resolver import (
    Geometric,
    Kinematic,
    PreviousState,
    ThreeSetpointResolver,
    residuals,
)
from reconstruct.status import SolutionStatus
from tests.strategies import seeds

RESOLVER = ThreeSetpointResolver()
THR = 1e-11


def _unit(rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def _cone_through(truth: Rotation, u: np.ndarray, a: np.ndarray) -> Geometric:
    return Geometric(u, a, float(np.arccos(np.clip(truth.apply(u) @ a, -1, 1))), THR)


def _case(seed: int, kinds: str):
    rng = np.random.default_rng(seed)
    q0 = Rotation.random(random_state=rng)
    omega = _unit(rng) * rng.uniform(0.01, 0.3)
    h = float(rng.choice([0.5, -0.5, 2.0]))
    truth = Rotation.from_rotvec(-omega * h) * q0
    prev = PreviousState(q0, omega + _unit(rng) * 0.05, h)
    sps = []
    for k in kinds:
        a = _unit(rng)
        sps.append(
            _cone_through(truth, _unit(rng), a)
            if k == 'G'
            else Kinematic(a, float(omega @ a), 1e-12)
        )
    return truth, sps, prev


@pytest.mark.parametrize('kinds', ['GGG', 'GGK', 'GKK', 'KKK', 'KGG', 'GKG'])
@settings(max_examples=25)
@given(seed=seeds)
def test_true_attitude_is_among_the_solutions(kinds: str, seed: int):
    truth, sps, prev = _case(seed, kinds)
    sol = RESOLVER.solve(sps, prev if 'K' in kinds else None)
    assert sol.candidates, sol.status
    distance = min((c * truth.inv()).magnitude() for c in sol.candidates)
    assert distance < 1e-9
    for cand in sol.candidates:
        res = residuals(sps, cand, prev)[0]
        assert np.all(np.abs(res) <= 10 * np.array([s.threshold for s in sps]) + 1e-15)


def test_extrapolation_shortcut_returns_the_extrapolated_attitude():
    truth, sps, prev = _case(3, 'GGK')
    omega = (prev.body_from_gcrf * truth.inv()).as_rotvec() / prev.h
    exact = PreviousState(prev.body_from_gcrf, omega, prev.h)
    sol = RESOLVER.solve(sps, exact)
    assert sol.status is SolutionStatus.SOLVED
    assert (sol.body_from_gcrf * truth.inv()).magnitude() < 1e-12
    assert len(sol.candidates) == 1


# --- an independent dense scan, for the number of solutions of three cones ---------------------


def _triad(b1, b2, r1, r2) -> np.ndarray:
    def frame(u, v):
        t2 = np.cross(u, v)
        t2 /= np.linalg.norm(t2, axis=-1, keepdims=True)
        return np.stack([u, t2, np.cross(u, t2)], axis=-1)

    return frame(b1, b2) @ np.swapaxes(
        frame(np.broadcast_to(r1, b1.shape), np.broadcast_to(r2, b1.shape)), -1, -2
    )


def _dense_count(s1: Geometric, s2: Geometric, s3: Geometric, n: int = 200_000) -> int:
    """Count the attitudes meeting three cones by walking the body image of v1 around its cone."""
    a1, a2 = s1.axis_body, s2.axis_body
    e1 = np.cross(a1, [1.0, 0, 0] if abs(a1[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a1, e1)
    psi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    b1 = np.cos(s1.half_angle) * a1 + np.sin(s1.half_angle) * (
        np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2
    )
    cos_alpha = float(s1.target_gcrf @ s2.target_gcrf)
    # b2 at angle α from b1 and at angle μ2 from a2: p = x b1 + y a2 + z (b1 ∧ a2)
    d = b1 @ a2
    den = 1 - d * d
    x = (cos_alpha - d * np.cos(s2.half_angle)) / den
    y = (np.cos(s2.half_angle) - d * cos_alpha) / den
    base = x[:, None] * b1 + y[:, None] * a2
    rest = (1 - np.einsum('ij,ij->i', base, base)) / den
    ok = rest >= 0
    count = 0
    values = []
    for sign in (1.0, -1.0):
        z = sign * np.sqrt(np.where(ok, rest, 0))
        b2 = base + z[:, None] * np.cross(b1, a2)
        m = _triad(b1, b2, s1.target_gcrf, s2.target_gcrf)
        seen = m @ s3.target_gcrf
        g = np.arccos(np.clip(seen @ s3.axis_body, -1, 1)) - s3.half_angle
        values.append(np.where(ok, g, np.nan))
    # The two branches join where the intersection vanishes: walk them as one closed loop.
    for g in values:
        valid = np.isfinite(g)
        count += int(np.sum(valid & np.roll(valid, -1) & (np.sign(g) != np.sign(np.roll(g, -1)))))
    # Sign changes across a junction (end of one branch into the other) close the loop.
    if not ok.all():
        edges = np.flatnonzero(ok & ~np.roll(ok, -1))
        for k in edges:
            count += int(np.sign(values[0][k]) != np.sign(values[1][k]))
        starts = np.flatnonzero(ok & ~np.roll(ok, 1))
        for k in starts:
            count += int(np.sign(values[0][k]) != np.sign(values[1][k]))
    return count


@pytest.mark.parametrize('seed', range(30))
def test_solution_count_equals_an_independent_dense_scan(seed: int):
    _, sps, _ = _case(seed, 'GGG')
    sol = RESOLVER.solve(sps)
    assert _dense_count(*sps) == len(sol.candidates)


# --- singular and degenerate cases ---------------------------------------------------------


def _singular_case(seed: int, at_pi: bool, right: bool):
    """v1's body image is ±a2 at the truth: the θ = 0 (or π) continuation and its fixed family."""
    rng = np.random.default_rng(seed)
    truth = Rotation.random(random_state=rng)
    v1, v2, v3 = (_unit(rng) for _ in range(3))
    a2 = truth.apply(v1) * (-1 if at_pi else 1)
    if right:
        a1 = np.cross(a2, _unit(rng))
        a1 /= np.linalg.norm(a1)
    else:
        a1 = _unit(rng)
    s1 = _cone_through(truth, v1, a1)
    s2 = _cone_through(truth, v2, a2)
    s3 = _cone_through(truth, v3, _unit(rng))
    return truth, [s1, s2, s3]


@pytest.mark.parametrize('at_pi', [False, True])
@pytest.mark.parametrize('right', [False, True])
@pytest.mark.parametrize('seed', range(6))
def test_solutions_at_the_theta_0_and_pi_continuations(at_pi: bool, right: bool, seed: int):
    from reconstruct.families import geometric_families

    truth, sps = _singular_case(seed, at_pi, right)
    models = {
        f.model
        for f in geometric_families(
            sps[0].target_gcrf,
            sps[0].axis_body,
            sps[0].half_angle,
            sps[1].target_gcrf,
            sps[1].axis_body,
            sps[1].half_angle,
        )
    }
    assert 'fixed_v1' in models
    assert any(m.startswith('continuation_pi' if at_pi else 'continuation_0') for m in models)
    sol = RESOLVER.solve(sps)
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9


def test_right_angle_case_uses_both_kinds_of_fixed_family():
    from reconstruct.families import geometric_families

    rng = np.random.default_rng(2)
    truth = Rotation.random(random_state=rng)
    v1 = _unit(rng)
    v2 = np.cross(v1, _unit(rng))
    v2 /= np.linalg.norm(v2)
    a2 = truth.apply(v1)
    a1 = truth.apply(v2)  # γ = π/2, v1 ⟂ a1, v2 ⟂ a2: μ1 = μ2 = α12 = π/2
    s1, s2 = _cone_through(truth, v1, a1), _cone_through(truth, v2, a2)
    fams = geometric_families(v1, a1, s1.half_angle, v2, a2, s2.half_angle)
    assert sorted(f.model for f in fams) == ['fixed_v1', 'fixed_v1', 'fixed_v2', 'fixed_v2']
    s3 = _cone_through(truth, _unit(rng), _unit(rng))
    sol = RESOLVER.solve([s1, s2, s3])
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9


def test_two_setpoints_on_one_target_with_equal_cones_is_ill_posed():
    rng = np.random.default_rng(4)
    truth = Rotation.random(random_state=rng)
    sun = _unit(rng)
    a = _unit(rng)
    s = _cone_through(truth, sun, a)
    third = _cone_through(truth, _unit(rng), _unit(rng))
    sol = RESOLVER.solve([s, Geometric(sun, a, s.half_angle, THR), third])
    assert sol.status is SolutionStatus.ILL_POSED
    assert 'equal cones' in sol.reason


@pytest.mark.parametrize('seed', range(5))
def test_two_setpoints_on_one_target_sun_yaw_and_pitch(seed: int):
    rng = np.random.default_rng(seed)
    truth = Rotation.random(random_state=rng)
    sun = _unit(rng)
    s1, s2 = _cone_through(truth, sun, _unit(rng)), _cone_through(truth, sun, _unit(rng))
    s3 = _cone_through(truth, _unit(rng), _unit(rng))
    sol = RESOLVER.solve([s1, s2, s3])
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9


def test_tangent_cones_on_one_target():
    rng = np.random.default_rng(8)
    truth = Rotation.random(random_state=rng)
    sun = _unit(rng)
    b = truth.apply(sun)
    a1 = Rotation.from_rotvec(
        np.cross(b, [0, 0, 1.0]) / np.linalg.norm(np.cross(b, [0, 0, 1.0])) * 0.4
    ).apply(b)
    axis = np.cross(a1, b)
    axis /= np.linalg.norm(axis)
    a2 = Rotation.from_rotvec(axis * 0.7).apply(
        b
    )  # a1, b, a2 on one great circle: the cones touch at b
    s1, s2 = _cone_through(truth, sun, a1), _cone_through(truth, sun, a2)
    from reconstruct.families import geometric_families

    fams = geometric_families(sun, a1, s1.half_angle, sun, a2, s2.half_angle, tol=1e-9)
    assert [f.model for f in fams] == ['aligned']  # one touching point, one family
    sol = RESOLVER.solve([s1, s2, _cone_through(truth, _unit(rng), _unit(rng))])
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9


def test_incompatible_setpoints_give_no_solution():
    sun = np.array([1.0, 0, 0])
    s1 = Geometric(sun, np.array([0, 0, 1.0]), 0.2, THR)
    s2 = Geometric(sun, np.array([0, 0, -1.0]), 0.2, THR)  # the cones cannot meet
    sol = RESOLVER.solve(
        [s1, s2, Geometric(np.array([0, 1.0, 0]), np.array([1.0, 0, 0]), 1.0, THR)]
    )
    assert sol.status is SolutionStatus.NO_SOLUTION


def test_fields_of_view_reject_and_report_not_controllable():
    _, sps, _ = _case(5, 'GGG')
    blind = Geometric(
        sps[0].target_gcrf,
        sps[0].axis_body,
        sps[0].half_angle,
        THR,
        accept=lambda att: np.zeros(len(att), dtype=bool),
    )
    sol = RESOLVER.solve([blind, sps[1], sps[2]])
    assert sol.status is SolutionStatus.NOT_CONTROLLABLE
    assert sol.rejected >= 1


def test_several_solutions_are_reported_as_ambiguous():
    for seed in range(20):
        _, sps, _ = _case(seed, 'GGG')
        sol = RESOLVER.solve(sps)
        if len(sol.candidates) > 1:
            assert sol.status is SolutionStatus.AMBIGUOUS
            return
    pytest.fail('no ambiguous case in 20 random geometries')


def test_slew_at_one_degree_per_second_has_no_branch_jumps():
    """A 1°/s slew sampled at 10 Hz, solved epoch by epoch from the previous solution."""
    rng = np.random.default_rng(21)
    q0 = Rotation.random(random_state=rng)
    axis = _unit(rng)
    rate = np.radians(1.0)
    t = np.arange(0, 60, 0.1)
    truth = Rotation.from_rotvec(-np.outer(t, axis) * rate) * q0  # body turning about +axis
    u1, u2, u3 = (_unit(rng) for _ in range(3))
    a1, a2, a3 = (_unit(rng) for _ in range(3))
    prev = PreviousState(truth[0], axis * rate, 0.1)
    errors = []
    for k in range(1, t.size):
        sps = [_cone_through(truth[k], u, a) for u, a in ((u1, a1), (u2, a2), (u3, a3))]
        sol = RESOLVER.solve(sps, prev)
        errors.append((sol.body_from_gcrf * truth[k].inv()).magnitude())
        prev = PreviousState(sol.body_from_gcrf, sol.omega_body, 0.1)
    assert max(errors) < 1e-9


@given(st.floats(0.05, 3.0))
def test_declination_setpoint_cone_is_degenerate_only_at_the_pole(dec: float):
    from sensors.radec import DeclinationSensor
    from sensors.scene import Scene

    scene = Scene(np.zeros(1, np.int64), np.ones((1, 3)), np.ones((1, 3)))
    sp = DeclinationSensor('d').setpoint(np.array([np.pi / 2 - dec]), scene)
    assert bool(sp.valid[0]) == (dec > 1e-12)


@pytest.mark.parametrize('kinds', ['GG', 'KK'])
def test_two_setpoints_alone_return_their_families(kinds: str):
    truth, sps, prev = _case(9, kinds + 'G')
    fams = RESOLVER.families(sps[0], sps[1], prev)
    assert fams
    for fam in fams:
        for lo, hi in fam.intervals:
            theta = np.linspace(lo, hi, 50)
            att = fam.attitude(theta)
            res = residuals(sps[:2], att, prev)
            assert np.abs(res).max() < 1e-9  # every member meets both setpoints
    members = [fam.attitude(np.linspace(lo, hi, 4001)) for fam in fams for lo, hi in fam.intervals]
    assert (
        min(((m * truth.inv()).magnitude()).min() for m in members) < 1e-2
    )  # the truth is on a family


def test_a_dihedral_half_plane_cuts_the_theta_domain():
    """Plane cones with the first one's half-plane as a sector: the scan keeps exactly the
    solutions whose first target lies in that half-plane, and the truth among them."""
    kept_total = full_total = 0
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        truth = Rotation.random(random_state=rng)
        sps = []
        for _ in range(3):
            u = _unit(rng)
            seen = truth.apply(u)
            axis = np.cross(seen, _unit(rng))
            axis /= np.linalg.norm(axis)  # a plane through the truth's image: a dihedral setpoint
            sps.append(Geometric(u, axis, np.pi / 2, THR))
        # The half-plane the truth's image lies in, normal to the plane's axis.
        seen1 = truth.apply(sps[0].target_gcrf)
        sector = seen1 - (seen1 @ sps[0].axis_body) * sps[0].axis_body
        sector /= np.linalg.norm(sector)
        with_sector = Geometric(sps[0].target_gcrf, sps[0].axis_body, np.pi / 2, THR, None, sector)
        full = RESOLVER.solve(sps)
        cut = RESOLVER.solve([with_sector, sps[1], sps[2]])
        keep = [c for c in full.candidates if c.apply(sps[0].target_gcrf) @ sector > 1e-9]
        assert len(cut.candidates) == len(keep)
        assert min((c * truth.inv()).magnitude() for c in cut.candidates) < 1e-9
        for c in cut.candidates:
            assert c.apply(sps[0].target_gcrf) @ sector >= -1e-9
        kept_total += len(cut.candidates)
        full_total += len(full.candidates)
    assert kept_total < full_total  # the mirrored half-plane's solutions are gone


def test_zero_on_a_steep_branch_near_a_family_end_is_refined_to_the_threshold():
    """Regression (a random KGG case): the true attitude sits 3e-4 rad from the end of a
    family's θ interval, where the rate error is steep (≈ 800 per radian of θ). The bracket
    must narrow to a few ulps, not 1e-13, for the zero to meet the 1e-12 rad/s threshold."""
    truth, sps, prev = _case(4004297, 'KGG')
    sol = RESOLVER.solve(sps, prev)
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9
    assert sol.status == SolutionStatus.AMBIGUOUS  # two attitudes meet the three setpoints


def test_zero_in_a_bracket_bent_by_an_extremum_is_refined():
    """Regression (a random GGK case): two zeros 0.006 rad apart in θ, one of them in a scan
    piece with an extremum and ends of opposite signs; the cubic steps crawled there until the
    bisection safeguard."""
    truth, sps, prev = _case(536870913, 'GGK')
    sol = RESOLVER.solve(sps, prev)
    assert min((c * truth.inv()).magnitude() for c in sol.candidates) < 1e-9


@pytest.mark.parametrize('kinds', ['GGG', 'GGK', 'GKG', 'KGG', 'GKK', 'KGK'])
@pytest.mark.parametrize('position', [0, 1, 2])
@settings(max_examples=15)
@given(seed=seeds)
def test_a_half_plane_holds_wherever_its_setpoint_stands(kinds: str, position: int, seed: int):
    """A sector on the geometric setpoint at any position: exactly the solutions without it
    that put its target in its half-plane, the truth among them (#20, deliver 3)."""
    if kinds[position] != 'G':
        position = kinds.index('G')
    truth, sps, prev = _case(seed, kinds)
    sp = sps[position]
    seen = truth.apply(sp.target_gcrf)
    # a half-plane the truth's image lies in, bounded by the plane through the cone's axis
    side = np.cross(sp.axis_body, _unit(np.random.default_rng(seed + 1)))
    side /= np.linalg.norm(side)
    sector = side if seen @ side >= 0 else -side
    with_sector = Geometric(sp.target_gcrf, sp.axis_body, sp.half_angle, THR, None, sector)
    sectored = [*sps[:position], with_sector, *sps[position + 1 :]]
    p = prev if 'K' in kinds else None
    full = RESOLVER.solve(sps, p)
    cut = RESOLVER.solve(sectored, p)
    expected = [c for c in full.candidates if c.apply(sp.target_gcrf) @ sector >= 1e-9]
    assert cut.candidates, cut.status
    assert len(cut.candidates) == len(expected) or any(
        abs(c.apply(sp.target_gcrf) @ sector) < 1e-9 for c in full.candidates
    )  # a solution on the boundary itself may go either way
    for c in cut.candidates:
        assert c.apply(sp.target_gcrf) @ sector >= -1e-9
    assert min((c * truth.inv()).magnitude() for c in cut.candidates) < 1e-9
