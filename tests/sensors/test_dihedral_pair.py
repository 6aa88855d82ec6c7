"""A pair of dihedral angles back to the target's direction, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from sensors.dihedral import DihedralSensor
from sensors.dihedral_pair import DihedralPair


def _pair(s1, r1, s2, r2) -> DihedralPair:
    return DihedralPair(
        DihedralSensor('a', sensitive=np.asarray(s1, float), zero_reference=np.asarray(r1, float)),
        DihedralSensor('b', sensitive=np.asarray(s2, float), zero_reference=np.asarray(r2, float)),
    )


def _angle(v, s, r0):
    """Dihedral angle by hand: from the half-plane (s, r0) to the half-plane (s, v)."""
    s = s / np.linalg.norm(s)
    n0 = np.cross(s, r0)
    n0 /= np.linalg.norm(n0)
    d0 = np.cross(n0, s)
    return np.arctan2(v @ n0, v @ d0)


def test_two_axis_sensor_matches_the_tangent_closed_form():
    pair = _pair([1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1])
    rng = np.random.default_rng(1)
    v = rng.normal(size=(500, 3))
    v[:, 2] = np.abs(v[:, 2]) + 0.3  # in front of the boresight
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    alpha = np.arctan2(-v[:, 1], v[:, 2])  # about x
    beta = np.arctan2(v[:, 0], v[:, 2])  # about y
    got = pair.direction_body(np.column_stack([alpha, beta]))
    closed = np.column_stack([np.tan(beta), -np.tan(alpha), np.ones(len(v))])
    closed /= np.linalg.norm(closed, axis=1, keepdims=True)
    np.testing.assert_allclose(got, closed, atol=1e-12)
    np.testing.assert_allclose(got, v, atol=1e-12)


def test_any_axes_and_directions_round_trip_through_hand_made_angles():
    rng = np.random.default_rng(2)
    for _ in range(20):
        s1, r1, s2, r2 = rng.normal(size=(4, 3))
        pair = _pair(s1, r1, s2, r2)
        v = rng.normal(size=(200, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        angles = np.column_stack([_angle(v, s1, r1), _angle(v, s2, r2)])
        got = pair.direction_body(angles)
        # away from the plane of the two axes, where the half-planes meet at a wide angle
        normal = np.cross(s1, s2) / np.linalg.norm(np.cross(s1, s2))
        ok = np.abs(v @ normal) > 0.05
        np.testing.assert_allclose(got[ok], v[ok], atol=1e-9)


def test_the_catalogue_measurement_is_the_hand_made_angle():
    from scipy.spatial.transform import Rotation

    from sensors.scene import Scene
    from sensors.targets import DirectionTarget
    from sensors.timescales import utc_ns_from_iso

    rng = np.random.default_rng(3)
    t = np.full(50, utc_ns_from_iso('2026-01-01T00:00:00'), dtype=np.int64)
    scene = Scene(t, np.tile([7e6, 0.0, 0.0], (50, 1)), np.tile([0.0, 7.5e3, 0.0], (50, 1)))
    target = DirectionTarget(np.array([0.3, -0.5, 0.8]))
    s1, r1 = np.array([1.0, 0.2, 0.0]), np.array([0.0, 0.1, 1.0])
    sensor = DihedralSensor('a', sensitive=s1, zero_reference=r1, target=target)
    att = Rotation.from_rotvec(rng.normal(size=(50, 3)))
    v = att.apply(target.direction_gcrf(scene))
    np.testing.assert_allclose(sensor.measure(scene, att), _angle(v, s1, r1), atol=1e-12)


def test_sensitivity_bounds_how_far_an_angle_error_moves_the_direction():
    pair = _pair([1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1])
    rng = np.random.default_rng(4)
    angles = rng.uniform(-1.0, 1.0, (1000, 2))
    base = pair.direction_body(angles)
    bound = pair.sensitivity(angles)
    for _ in range(5):
        d = rng.normal(size=2)
        d *= 1e-7 / np.linalg.norm(d)
        shift = np.linalg.norm(pair.direction_body(angles + d) - base, axis=1) / 1e-7
        assert np.all(shift <= bound * (1 + 1e-4))
    # in the plane of the other axis an angle turns the direction by itself: sensitivity 1
    assert pair.sensitivity([[0.3, 0.0]])[0] == pytest.approx(1.0, abs=1e-6)
    # inside a 60° field it stays within 25 % of 1
    v = rng.normal(size=(5000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v = v[v[:, 2] > np.cos(np.radians(60))]
    inside = np.column_stack([np.arctan2(-v[:, 1], v[:, 2]), np.arctan2(v[:, 0], v[:, 2])])
    assert 1.0 <= np.nanmax(pair.sensitivity(inside)) < 1.3  # 1.25 on the diagonals at 60°


def test_singular_geometry_and_bad_input_are_nan_or_refused():
    pair = _pair([1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1])
    # a target in the plane of both axes: the two half-planes are that plane
    v = np.array([[1.0, 1.0, 1e-9]]) / np.sqrt(2)
    angles = np.column_stack([np.arctan2(-v[:, 1], v[:, 2]), np.arctan2(v[:, 0], v[:, 2])])
    assert np.all(np.isnan(pair.direction_body(angles)))
    assert np.all(np.isnan(pair.direction_body([[np.nan, 0.1]])))
    with pytest.raises(ValueError, match='two different sensitive axes'):
        _pair([1, 0, 0], [0, 0, 1], [2, 0, 0], [0, 1, 0])
