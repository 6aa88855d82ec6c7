"""Vectors, quaternions and their roles found by name among a packet's fields or a table's parameters."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from replay.analysis.named_roles import Number, direction_of, groups, role_of

T = np.arange(50, dtype=np.int64) * 100_000_000


def _n(label, values, topic=None, field='value', unit=None):
    return Number(label, topic or label, field, np.asarray(values, np.float64), T, unit)


def test_axes_make_vectors_and_unit_quaternions_and_names_give_roles():
    q = Rotation.random(50, random_state=1).as_quat()  # x, y, z, w
    rates = np.random.default_rng(2).normal(0, 1e-3, (50, 3))
    items = [_n(f'GYRO_RATE_{a}', rates[:, k]) for k, a in enumerate('XYZ')]
    items += [_n(f'Q_ECI2BODY_{a}', q[:, k]) for k, a in enumerate('XYZW')]
    items += [_n(f'TEMP_{a}', np.full(50, 290.0)) for a in 'XY']  # two axes: no vector
    items += [_n(f'POS_{a}', np.full(50, 7e6)) for a in 'XYZ']  # a vector without a role
    found = {g.stem: g for g in groups(items)}
    assert set(found) == {'GYRO_RATE', 'Q_ECI2BODY', 'POS'}
    assert role_of(found['GYRO_RATE']) == 'gyro' and role_of(found['POS']) is None
    quat = found['Q_ECI2BODY']
    assert quat.kind == 'quaternion' and quat.scalar == 'last'
    assert direction_of(quat) == 'body_from_gcrf'
    assert [m.label for m in quat.members] == [f'Q_ECI2BODY_{a}' for a in 'XYZW']


def test_four_numbers_that_are_not_unit_are_no_quaternion():
    items = [_n(f'CUR_{a}', np.full(50, 2.0)) for a in 'XYZW']
    assert [g.kind for g in groups(items)] == ['vector']  # X, Y, Z: a vector, W left out


def test_numbered_quaternions_say_where_the_scalar_is_only_for_q0():
    q = Rotation.random(50, random_state=3).as_quat()
    zero = groups([_n(f'Q{k}', q[:, (k - 1) % 4]) for k in range(4)])  # Q0 the scalar
    one = groups([_n(f'Q{k}', q[:, k - 1]) for k in range(1, 5)])
    assert zero[0].scalar == 'first' and one[0].scalar is None


def test_array_fields_of_a_packet_are_vectors_and_directions_read_both_ways():
    rates = np.random.default_rng(4).normal(0, 1e-3, (50, 3))
    found = groups([_n('imu.GYRO', rates, topic='imu', field='GYRO')])
    assert found[0].kind == 'vector' and role_of(found[0]) == 'gyro'
    q = Rotation.random(50, random_state=5).as_quat()
    b2i = groups([_n(f'ATT_Q_B2ECI_{a}', q[:, k]) for k, a in enumerate('XYZW')])[0]
    assert direction_of(b2i) == 'gcrf_from_body'
