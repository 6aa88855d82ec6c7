"""MARMOTTES quaternions against the annex A matrix (not a round trip)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from sensors.quaternions import make_continuous, marmottes_from_rotation, rotation_from_marmottes


def annex_a_matrix(q: np.ndarray) -> np.ndarray:
    """MARMOTTES annex A: the inertial → satellite direction-cosine matrix of Q = (q0, q1, q2, q3)."""
    q0, q1, q2, q3 = q
    return np.array(
        [
            [2 * (q0 * q0 + q1 * q1) - 1, 2 * (q1 * q2 + q0 * q3), 2 * (q1 * q3 - q0 * q2)],
            [2 * (q1 * q2 - q0 * q3), 2 * (q0 * q0 + q2 * q2) - 1, 2 * (q2 * q3 + q0 * q1)],
            [2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), 2 * (q0 * q0 + q3 * q3) - 1],
        ]
    )


quats = (
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: np.array(v) / np.linalg.norm(v))
)


@given(quats)
def test_body_from_inertial_matrix_is_annex_a(q: np.ndarray):
    np.testing.assert_allclose(
        rotation_from_marmottes(q).as_matrix(), annex_a_matrix(q), atol=1e-14
    )


def test_reordering_alone_would_give_the_transpose():
    q = np.array([0.9, 0.1, -0.3, 0.3])
    q /= np.linalg.norm(q)
    reordered = Rotation.from_quat(q, scalar_first=True).as_matrix()
    np.testing.assert_allclose(reordered, annex_a_matrix(q).T, atol=1e-14)


def test_frame_rotation_about_z():
    # Annex E: Q_att = (cos θ/2, sin θ/2 k) for satellite axes turned by +θ from the inertial axes.
    theta = 0.3
    body_from_inertial = rotation_from_marmottes([np.cos(theta / 2), 0, 0, np.sin(theta / 2)])
    np.testing.assert_allclose(
        body_from_inertial.apply([1.0, 0, 0]), [np.cos(theta), -np.sin(theta), 0], atol=1e-15
    )


@given(quats)
def test_back_to_marmottes_gives_the_same_matrix(q: np.ndarray):
    back = marmottes_from_rotation(rotation_from_marmottes(q))
    assert back[0] >= 0
    np.testing.assert_allclose(annex_a_matrix(back), annex_a_matrix(q), atol=1e-14)


def test_make_continuous_removes_sign_jumps():
    r = Rotation.from_rotvec(np.outer(np.linspace(0, 6, 200), [0, 0, 1.0]))
    q = r.as_quat(canonical=True)
    q[50:] *= -1
    out = make_continuous(q)
    assert (np.einsum('ij,ij->i', out[1:], out[:-1]) > 0).all()
    np.testing.assert_allclose(Rotation.from_quat(out).as_matrix(), r.as_matrix(), atol=1e-14)


def test_array_helpers_equal_scipy():
    from sensors.quaternions import (
        compose_xyzw,
        cross3,
        rotate_xyzw,
        rotvec_from_xyzw,
        xyzw_from_rotvec,
    )

    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    v = np.random.default_rng(3).normal(size=(50, 3))
    assert (
        (Rotation.from_quat(compose_xyzw(a.as_quat(), b.as_quat())) * (a * b).inv()).magnitude()
        < 1e-14
    ).all()
    np.testing.assert_allclose(rotate_xyzw(a.as_quat(), v), a.apply(v), atol=1e-13)
    rv = np.vstack([a.as_rotvec(), 1e-9 * v, np.zeros((1, 3))])
    np.testing.assert_allclose(xyzw_from_rotvec(rv), Rotation.from_rotvec(rv).as_quat(), atol=1e-15)
    np.testing.assert_allclose(rotvec_from_xyzw(-a.as_quat()), a.as_rotvec(), atol=1e-13)
    np.testing.assert_allclose(cross3(v, v[::-1]), np.cross(v, v[::-1]), atol=1e-15)
