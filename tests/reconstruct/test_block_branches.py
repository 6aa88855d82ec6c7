"""The block shortcut near a bifurcation: two solution branches of (Sun aspect, Canopus, Sun
dihedral) cross during an Earth-pointing pass with a yaw wobble. Just before the crossing the
branches are a fraction of a milliradian apart, so a Gauss–Newton start from a long-horizon
prediction may converge onto the other one; the kink check (a change of rate far beyond the
motion's own) must hand those epochs to the full scan, which reports the ambiguity."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import reconstruct.block_shortcut as block_shortcut
from reconstruct.pass_resolution import resolve_pass
from reconstruct.status import SolutionStatus
from sensors.dihedral import DihedralSensor
from sensors.frames import lvlh_ccsds_from_gcrf
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import CANOPUS, SunTarget
from sensors.timescales import utc_ns_from_iso
from sensors.vector import VectorSensor

T0 = utc_ns_from_iso('2026-06-21T06:00:00')
#: The epoch (10 Hz from T0) where the branches cross, found by the full scan's ambiguity.
CROSSING = 28_979


def _case(first: int = 26_000, last: int = 30_000):
    sun0 = Scene(np.array([T0]), np.zeros((1, 3)), np.zeros((1, 3))).sun_gcrf[0]
    orbit = KeplerJ2Orbit.from_elements(
        T0, 7_078e3, 0.001, np.radians(98.2), np.arctan2(sun0[1], sun0[0]) - np.pi / 2, 0.0, 0.0
    )
    t = T0 + np.arange(first, last, dtype=np.int64) * 100_000_000
    scene = Scene.from_orbit(orbit, t)
    yaw = np.radians(3.0) * np.sin(2 * np.pi * (t - T0) * 1e-9 / 60.0)
    truth = Rotation.from_rotvec(np.outer(yaw, [0, 0, 1.0])) * lvlh_ccsds_from_gcrf(
        scene.r_gcrf, scene.v_gcrf
    )
    sensors = [
        VectorSensor(
            'sun_aspect', reference=np.array([0.0, -1.0, 1.0]) / np.sqrt(2), precision=1e-9
        ),
        VectorSensor(
            'canopus', reference=np.array([1.0, 0.0, 0.0]), target=CANOPUS, precision=1e-9
        ),
        DihedralSensor(
            'sun_dihedral',
            sensitive=np.array([0.0, 0.0, 1.0]),
            zero_reference=np.array([1.0, 0.0, 0.0]),
            target=SunTarget(),
            precision=1e-9,
        ),
    ]
    values = np.column_stack([s.measure(scene, truth) for s in sensors])
    return sensors, values, scene, truth, first


def _errors(series, truth):
    return (Rotation.from_quat(series.body_from_gcrf_xyzw) * truth.inv()).magnitude()


def test_the_crossing_is_reported_and_the_true_branch_kept():
    sensors, values, scene, truth, first = _case()
    series = resolve_pass(sensors, values, scene, initial=truth[0])
    err = _errors(series, truth)
    assert series.solved.all()
    ambiguous = np.flatnonzero(series.status == SolutionStatus.AMBIGUOUS) + first
    assert np.any(np.abs(ambiguous - CROSSING) <= 1)
    # away from the crossing itself, the true branch to the solver's precision
    far = np.abs(np.arange(len(series)) + first - CROSSING) > 1
    assert err[far].max() < 1e-7
    assert err.max() < 1e-5


@pytest.mark.parametrize('kink_check', [True, False])
def test_kink_check_keeps_the_branch_when_every_epoch_starts_far(monkeypatch, kink_check):
    """Single-level refinement (no coarse level): every epoch of a block starts from the
    long-horizon extrapolation, the hard case. With the kink check the true branch is kept;
    without it the same pass slides onto the other branch (so the check is what holds it)."""
    monkeypatch.setattr(block_shortcut, 'COARSE_STRIDE', 10**9)
    if not kink_check:
        monkeypatch.setattr(block_shortcut, 'MIN_KINK', np.inf)
    sensors, values, scene, truth, _ = _case()
    series = resolve_pass(sensors, values, scene, initial=truth[0])
    worst = _errors(series, truth).max()
    if kink_check:
        assert worst < 1e-5
    else:
        assert worst > 1e-2


@pytest.mark.parametrize('stride', [4, 16, 64])
def test_coarse_stride_does_not_change_the_solution(monkeypatch, stride):
    monkeypatch.setattr(block_shortcut, 'COARSE_STRIDE', stride)
    sensors, values, scene, truth, _ = _case(27_000, 28_000)
    series = resolve_pass(sensors, values, scene, initial=truth[0])
    assert series.solved.all()
    assert _errors(series, truth).max() < 1e-7


def test_compiled_refinement_agrees_with_the_numpy_reference():
    rng = np.random.default_rng(0)
    k = 2000
    truth = Rotation.random(k, random_state=1)
    start = (Rotation.from_rotvec(rng.normal(size=(k, 3)) * 0.02) * truth).as_quat()
    targets = rng.normal(size=(k, 3, 3))
    targets /= np.linalg.norm(targets, axis=2, keepdims=True)
    axes = rng.normal(size=(k, 3, 3))
    axes /= np.linalg.norm(axes, axis=2, keepdims=True)
    seen = np.stack([truth.apply(targets[:, j]) for j in range(3)], axis=1)
    halves = np.arccos(np.clip(np.einsum('kji,kji->kj', seen, axes), -1, 1))
    ref = block_shortcut.refine_geometric(start, targets, axes, halves, backend='numpy')
    got = block_shortcut.refine_geometric(start, targets, axes, halves)
    ok = ref[3] < block_shortcut.MAX_CONDITION
    assert ok.mean() > 0.9
    for a, b in zip(ref[:3], got[:3], strict=True):
        assert np.max(np.abs(a[ok] - b[ok])) < 1e-10
    # nearly all converge within the iterations (random cones: a few start too far; the
    # shortcut then hands those epochs to the full scan, as its residual check says)
    assert np.mean(np.max(np.abs(got[1][ok]), axis=1) < 1e-12) > 0.95
