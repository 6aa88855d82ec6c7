"""The compiled family scan (``scan_kernel``) against its numpy reference and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from reconstruct import scan_kernel as sk
from reconstruct.families import geometric_families, kinematic_family
from reconstruct.resolver import Geometric, ThreeSetpointResolver, _setpoint_row
from tests.reconstruct.test_resolver import _case, _singular_case
from tests.strategies import seeds

COMPILED = ThreeSetpointResolver()
REFERENCE = ThreeSetpointResolver(compiled=False)


def _families(sps, prev):
    """The families of the triple's pair (as the resolver forms it) and the third setpoint."""
    geo = [s for s in sps if isinstance(s, Geometric)]
    kin = [s for s in sps if not isinstance(s, Geometric)]
    if len(geo) >= 2:
        s1, s2 = geo[0], geo[1]
        fams = geometric_families(
            s1.target_gcrf, s1.axis_body, s1.half_angle, s2.target_gcrf, s2.axis_body,
            s2.half_angle,
        )  # fmt: skip
        return fams, (geo[2:] + kin)[0]
    k1, k2 = kin[0], kin[1]
    fam = kinematic_family(
        k1.axis_body, k1.rate, k2.axis_body, k2.rate, prev.h, prev.body_from_gcrf, 0.4
    )
    return [fam], geo[0]


def _compiled_error(fam, third, prev, theta):
    g = _setpoint_row(third, prev)
    f = fam.packed()
    buf = np.empty((11, 3, 3))
    sk.prepare(f, g, buf)
    out = np.array([sk.third_error(f, g, t, buf) for t in theta])
    return out[:, 0], out[:, 1]


def _cases(seed):
    for kinds in ('GGG', 'GGK', 'GKK'):
        _, sps, prev = _case(seed, kinds)
        yield sps, prev
    for at_pi in (False, True):
        for right in (False, True):
            _, sps = _singular_case(seed, at_pi, right)
            yield sps, None


@settings(max_examples=15)
@given(seed=seeds)
def test_the_compiled_error_functions_are_the_dual_reference(seed):
    """f(θ) and f'(θ) of every family model, compiled, equal the ``Dual`` arithmetic's.

    Both are one arithmetic on the same inputs in another order: values agree to rounding
    (1e-12 of an angle, or of a rate times the step); derivatives to 1e-9 relative, and are
    infinite at the same abscissas (a family's branch ends).
    """
    models = set()
    for sps, prev in _cases(seed):
        fams, third = _families(sps, prev)
        for fam in fams:
            models.add(fam.model if hasattr(fam, 'model') else 'rate')
            ref, _ = REFERENCE._third_error(third, fam.image, prev)
            for lo, hi in fam.intervals:
                theta = np.linspace(lo, hi, 41)[1:-1]
                fv, fd = _compiled_error(fam, third, prev, theta)
                rv, rd = ref(theta)
                np.testing.assert_allclose(fv, rv, rtol=0, atol=1e-11)
                finite = np.isfinite(rd)
                assert (np.isfinite(fd) == finite).all()
                assert (np.abs(fd - rd)[finite] <= 1e-9 * np.maximum(1, np.abs(rd[finite]))).all()
    assert {'general', 'fixed_v1', 'rate'} <= models
    assert any(m.startswith('continuation') for m in models)


@settings(max_examples=15)
@given(seed=seeds)
def test_the_compiled_derivative_is_the_finite_difference(seed):
    """f'(θ) against central differences of f (δ = 1e-6: truncation ~1e-12 · f''')."""
    for sps, prev in _cases(seed):
        fams, third = _families(sps, prev)
        for fam in fams:
            for lo, hi in fam.intervals:
                theta = np.linspace(lo, hi, 23)[1:-1]
                _, fd = _compiled_error(fam, third, prev, theta)
                delta = 1e-6 * max(1.0, hi - lo)
                plus, _ = _compiled_error(fam, third, prev, theta + delta)
                minus, _ = _compiled_error(fam, third, prev, theta - delta)
                fdiff = (plus - minus) / (2 * delta)
                ok = np.isfinite(fd) & np.isfinite(fdiff) & (np.abs(fd) < 1e3)
                # rounding of f (1e-16) over 2δ, and the step's truncation
                tol = 1e-8 / delta + 1e-5 * np.maximum(1.0, np.abs(fd[ok]))
                assert (np.abs(fd[ok] - fdiff[ok]) <= tol).all()


@pytest.mark.parametrize('kinds', ['GGG', 'GGK', 'GKK', 'KKK', 'KGG', 'GKG'])
@settings(max_examples=20)
@given(seed=seeds)
def test_the_compiled_resolver_finds_the_reference_solutions(kinds, seed):
    """Status, candidates (to 1e-9 rad, the merge tolerance's tenth) and residuals as the reference."""
    _, sps, prev = _case(seed, kinds)
    prev = prev if 'K' in kinds else None
    ours, ref = COMPILED.solve(sps, prev), REFERENCE.solve(sps, prev)
    assert ours.status == ref.status
    assert len(ours.candidates) == len(ref.candidates)
    for c in ours.candidates:
        assert min((c * r.inv()).magnitude() for r in ref.candidates) < 1e-9
    if ref.body_from_gcrf is not None:
        assert (ours.body_from_gcrf * ref.body_from_gcrf.inv()).magnitude() < 1e-9
        np.testing.assert_allclose(ours.residuals, ref.residuals, rtol=0, atol=1e-10)


@pytest.mark.parametrize('at_pi', [False, True])
@pytest.mark.parametrize('right', [False, True])
@pytest.mark.parametrize('seed', range(4))
def test_the_compiled_resolver_at_the_singular_models(at_pi, right, seed):
    """The continuations at θ = 0 and π and the fixed-vector families, compiled as referenced."""
    _, sps = _singular_case(seed, at_pi, right)
    ours, ref = COMPILED.solve(sps), REFERENCE.solve(sps)
    assert ours.status == ref.status
    assert len(ours.candidates) == len(ref.candidates)
    for c in ours.candidates:
        assert min((c * r.inv()).magnitude() for r in ref.candidates) < 1e-9
