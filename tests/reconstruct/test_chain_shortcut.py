"""The shortcut for laws with kinematic setpoints: the compiled chain against its numpy
reference and finite differences, and whole passes of each law type against a truth built
here (its own orbit, LVLH pointing with a three-axis wobble, scipy's rotations for the rates).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from scipy.spatial.transform import Rotation

from reconstruct.chain_kernel import (
    GEOMETRIC,
    KINEMATIC,
    _row_residual,
    chain_loop,
    chain_reference,
)
from reconstruct.pass_resolution import resolve_pass
from reconstruct.status import SolutionStatus
from sensors.cones import Cone
from sensors.earth_sensor import EarthSensor
from sensors.frames import lvlh_ccsds_from_gcrf
from sensors.gyros import RateGyro
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.timescales import utc_ns_from_iso
from sensors.vector import VectorSensor
from tests.strategies import seeds

T0 = utc_ns_from_iso('2026-06-21T06:00:00')


def _random_chain(rng, kinds: str, k: int = 60, h: float = 0.1):
    """A chain of K epochs turning at a varying rate, and setpoints of the given kinds met there."""
    q0 = Rotation.random(random_state=rng)
    t = np.arange(1, k + 1) * h
    rates = rng.normal(0, 0.03, 3) + 0.01 * np.sin(t[:, None] * rng.uniform(0.5, 1.5, 3))
    att, p = [], q0
    for w in rates:
        p = Rotation.from_rotvec(-w * h) * p
        att.append(p)
    truth = Rotation.concatenate(att)
    kind = np.array([GEOMETRIC if c == 'G' else KINEMATIC for c in kinds])
    targets, axes, values = np.zeros((k, 3, 3)), np.zeros((k, 3, 3)), np.zeros((k, 3))
    for j in range(3):
        a = Rotation.random(random_state=rng).apply([0.0, 0.0, 1.0])
        axes[:, j] = a
        if kind[j] == GEOMETRIC:
            target = Rotation.random(random_state=rng).apply([1.0, 0.0, 0.0])
            targets[:, j] = target
            values[:, j] = np.arccos(np.clip(truth.apply(target) @ a, -1, 1))
        else:
            values[:, j] = rates @ a
    args = (q0.as_quat(), rates[0], np.full(k, h), kind, targets, axes, values)
    return args, truth


@pytest.mark.parametrize('kinds', ['GGK', 'GKK', 'KKK', 'GGG'])
@given(seed=seeds)
def test_the_compiled_chain_is_its_numpy_reference(kinds, seed):
    args, truth = _random_chain(np.random.default_rng(seed), kinds)
    rest = (np.full(3, 1e-9), 6, 0.3, 1e4)
    n, q, res, w, _, cond = chain_loop(*args, *rest)
    rn, rq, rres, rw, _, _ = chain_reference(*args, *rest)
    # the two may part where an epoch sits on an acceptance bound; up to there, one arithmetic,
    # each stopped within its tolerance (1e-2 of the 1e-9 threshold): the attitudes agree to
    # that tolerance times the constraints' condition number, the rates to that over the step.
    # Where a rate ties an epoch to the last, a poorly conditioned geometry can make the chain's
    # recursion itself unstable (seed 1822: errors grow ×2 a step at conditions of 500–5000
    # until the chain has left the truth, every constraint still met): beyond the first epoch
    # 1e-7 rad off the truth, rounding is amplified without that bound, and is not compared.
    m = min(n, rn)
    off = (Rotation.from_quat(q[:m]) * truth[:m].inv()).magnitude() > 1e-7
    m = int(np.argmax(off)) if off.any() else m
    bound = 1e-12 + np.maximum.accumulate(cond[:m]) * 1e-11 * 2
    gap = (Rotation.from_quat(q[:m]) * Rotation.from_quat(rq[:m]).inv()).magnitude()
    assert (gap <= bound).all()
    assert (np.linalg.norm(w[:m] - rw[:m], axis=1) <= 2 * bound / args[2][:m] + 1e-10).all()
    assert (np.abs(res[:m] - rres[:m]) <= 2e-11).all()
    if 'G' not in kinds:  # rates alone always chain: the attitude is their integral
        assert n == args[2].size
        assert (Rotation.from_quat(q) * truth.inv()).magnitude().max() < 1e-9


@given(seed=seeds)
def test_the_kinematic_row_is_the_residual_derivative(seed):
    """Rows are minus d(residual)/dδ for Q = exp(δ) Q: central differences to 1e-7."""
    rng = np.random.default_rng(seed)
    p = Rotation.random(random_state=rng)
    q = Rotation.from_rotvec(rng.normal(0, 0.3, 3)) * p  # up to a large step: J_l⁻¹ matters
    a = Rotation.random(random_state=rng).apply([0.0, 0.0, 1.0])
    row = np.empty(3)
    _row_residual(KINEMATIC, tuple(q.as_quat()), tuple(p.as_quat()), np.zeros(3), a, 0.02, 0.1, row)
    eps = 1e-6
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        plus, minus = (tuple((Rotation.from_rotvec(s * d) * q).as_quat()) for s in (1, -1))
        scratch = np.empty(3)
        r_plus = _row_residual(
            KINEMATIC, plus, tuple(p.as_quat()), np.zeros(3), a, 0.02, 0.1, scratch
        )
        r_minus = _row_residual(
            KINEMATIC, minus, tuple(p.as_quat()), np.zeros(3), a, 0.02, 0.1, scratch
        )
        assert -(r_plus - r_minus) / (2 * eps) == pytest.approx(row[i], abs=1e-7)


def _pass(n: int, dt_s: float = 0.1):
    """An Earth-pointing pass (its own orbit) with a roll, pitch and yaw wobble; the mean rates."""
    orbit = KeplerJ2Orbit.from_elements(T0, 7_078e3, 0.001, np.radians(98.2), 0.3, 0.0, 0.0)
    t = T0 + np.round(np.arange(n) * dt_s * 1e9).astype(np.int64)
    scene = Scene.from_orbit(orbit, t)
    s = (t - T0) * 1e-9
    wobble = np.radians(
        np.column_stack(
            [0.5 * np.sin(2 * np.pi * s / 90), 0.4 * np.sin(2 * np.pi * s / 70 + 1),
             3.0 * np.sin(2 * np.pi * s / 60)]
        )
    )  # fmt: skip
    truth = Rotation.from_rotvec(wobble) * lvlh_ccsds_from_gcrf(scene.r_gcrf, scene.v_gcrf)
    # Ω over each step (into epoch k), as the kinematic setpoint means it: exp(−Ω h) Q_{k−1} = Q_k
    omega = -(truth[1:] * truth[:-1].inv()).as_rotvec() / dt_s
    return scene, truth, np.vstack([omega[:1], omega])


def _earth(name: str, axis) -> EarthSensor:
    return EarthSensor(
        name, sensitive=np.asarray(axis, float), zero_reference=np.array([0.0, 0.0, 1.0]),
        field_of_view=Cone([0, 0, 1], np.radians(30)), precision=1e-9,
    )  # fmt: skip


def _gyro(name: str, axis) -> RateGyro:
    return RateGyro(name, axis=np.asarray(axis, float), precision=1e-9)


def _solve(sensors, scene, truth, omega):
    values = np.column_stack(
        [
            s.measure_rate(omega) if isinstance(s, RateGyro) else s.measure(scene, truth)
            for s in sensors
        ]
    )
    rest = np.arange(1, len(scene))
    return resolve_pass(
        sensors, values[1:], scene.take(rest), initial=truth[0],
        initial_omega_body=omega[1], initial_t_ns=int(scene.t_ns[0]),
    )  # fmt: skip


def _check_series(series, truth):
    """Every epoch solved, the truth to 1e-6 rad, no branch jump (consecutive steps smooth)."""
    assert (series.status == SolutionStatus.SOLVED).all(), np.bincount(series.status)
    q = series.body_from_gcrf_xyzw
    err = (Rotation.from_quat(q) * truth.inv()).magnitude()
    steps = (Rotation.from_quat(q[1:]) * Rotation.from_quat(q[:-1]).inv()).magnitude()
    true_steps = (truth[1:] * truth[:-1].inv()).magnitude()
    assert err.max() < 1e-6
    assert np.abs(steps - true_steps).max() < 1e-6  # a jump to another branch would show here
    assert (np.einsum('ij,ij->i', q[1:], q[:-1]) > 0).all()
    return err.max()


def test_a_90_minute_pass_at_10_hz_with_the_mixed_earth_law():
    """Earth roll and pitch and a yaw gyro (GGK), 54,000 epochs: all through the shortcut."""
    scene, truth, omega = _pass(54_000)
    sensors = [_earth('roll', [1, 0, 0]), _earth('pitch', [0, 1, 0]), _gyro('yaw', [0, 0, 1])]
    series = _solve(sensors, scene, truth, omega)
    worst = _check_series(series, truth[1:])
    print(f'\nGGK, {len(series):,} epochs: max error {worst:.1e} rad')


@pytest.mark.parametrize(
    'make',
    [
        # the Earth roll fixes the rotation about x, the gyros those about y and z
        lambda: [_earth('roll', [1, 0, 0]), _gyro('gy', [0, 1, 0]), _gyro('gz', [0, 0, 1])],
        lambda: [_gyro('gx', [1, 0, 0]), _gyro('gy', [0, 1, 0]), _gyro('gz', [0, 0, 1])],
    ],
    ids=['GKK', 'KKK'],
)  # fmt: skip
def test_passes_with_one_or_no_geometric_setpoint(make):
    scene, truth, omega = _pass(6_000)
    series = _solve(make(), scene, truth, omega)
    _check_series(series, truth[1:])


def test_a_rotation_left_free_shows_in_the_observability():
    """A cone about +y with gyros on x and z: no row constrains the rotation about y (a cone
    is blind to turns about its own axis), so σ3 stays near zero at every epoch, where the
    Earth roll with gyros on y and z keeps it near 1; the resolver's ambiguities fall there."""
    scene, truth, omega = _pass(6_000)
    blind = [VectorSensor('sun', reference=np.array([0.0, 1.0, 0.0]), precision=1e-9),
             _gyro('gx', [1, 0, 0]), _gyro('gz', [0, 0, 1])]  # fmt: skip
    seeing = [_earth('roll', [1, 0, 0]), _gyro('gy', [0, 1, 0]), _gyro('gz', [0, 0, 1])]
    weak, good = (_solve(law, scene, truth, omega) for law in (blind, seeing))
    assert np.nanmax(weak.singular[:, 2]) < 1e-3  # only the rates' second-order terms remain
    assert np.nanmin(good.singular[:, 2]) > 0.9
    assert np.nanmax(good.condition) < 1.1
    assert (weak.status == SolutionStatus.AMBIGUOUS).any()


def test_observability_is_the_singular_values_of_the_residuals_jacobian():
    """σ1..σ3 against the full scan's own residuals (scipy rotations), differentiated centrally."""
    from reconstruct.resolver import Geometric, Kinematic, PreviousState, residuals

    scene, truth, omega = _pass(40)
    sensors = [_earth('roll', [1, 0, 0]), _earth('pitch', [0, 1, 0]), _gyro('yaw', [0, 0, 1])]
    series = _solve(sensors, scene, truth, omega)
    sub = scene.take(np.arange(1, len(scene)))
    values = np.column_stack(
        [
            s.measure_rate(omega[1:]) if isinstance(s, RateGyro) else s.measure(sub, truth[1:])
            for s in sensors
        ]
    )
    sps = [s.setpoint(values[:, j], sub) for j, s in enumerate(sensors)]
    q = Rotation.from_quat(series.body_from_gcrf_xyzw)
    for k in (1, 17, 38):
        row = [
            Kinematic.from_setpoint(sp, k) if j == 2 else Geometric.from_setpoint(sp, k)
            for j, sp in enumerate(sps)
        ]
        prev = PreviousState(q[k - 1], np.zeros(3), 0.1)
        jac = np.empty((3, 3))
        for i in range(3):
            d = np.zeros(3)
            d[i] = 1e-6
            plus = residuals(row, Rotation.from_rotvec(d) * q[k], prev)[0]
            minus = residuals(row, Rotation.from_rotvec(-d) * q[k], prev)[0]
            jac[:, i] = (plus - minus) / 2e-6
        jac[2] *= 0.1  # the rate's residual as an angle over the step, as the rows take it
        np.testing.assert_allclose(
            series.singular[k], np.linalg.svd(jac, compute_uv=False), atol=1e-6
        )


@given(seed=seeds)
def test_closed_form_singular_values_equal_lapacks(seed):
    """Random rows and rows nearly dependent (a bifurcation's): within 1e-8 of numpy's SVD."""
    from reconstruct.observability import _singular_values_3x3

    rng = np.random.default_rng(seed)
    rows = rng.normal(size=(200, 3, 3))
    rows[100:, 2] = rows[100:, 0] * rng.normal() + rng.normal(size=(100, 3)) * 10.0 ** rng.uniform(
        -9, -2, (100, 1)
    )
    rows[150] = np.nan
    got = _singular_values_3x3(rows)
    want = np.linalg.svd(np.nan_to_num(rows), compute_uv=False)
    assert np.isnan(got[150]).all()
    keep = np.arange(200) != 150
    np.testing.assert_allclose(
        got[keep], want[keep], atol=1e-8 * np.abs(want[keep]).max(), rtol=1e-9
    )
