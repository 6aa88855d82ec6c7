"""The /tf_static tree: composition along the tree in both directions, checked against
rotations composed by hand, and a transform that is not a rotation named."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ingest.errors import FormatError
from ingest.static_transforms import FrameTree, StaticTransform, read_static_transforms


def _tree():
    a = Rotation.from_euler('xyz', [10, 20, 30], degrees=True)  # base_link_from_imu
    b = Rotation.from_euler('zyx', [-40, 5, 70], degrees=True)  # imu_from_st
    c = Rotation.from_euler('y', 90, degrees=True)  # base_link_from_sun
    tree = FrameTree({
        'imu': StaticTransform('base_link', 'imu', a, (0, 0, 0)),
        'st': StaticTransform('imu', 'st', b, (0, 0, 0)),
        'sun': StaticTransform('base_link', 'sun', c, (0, 0, 0)),
    })  # fmt: skip
    return tree, a, b, c


def test_rotations_compose_along_the_tree_both_ways():
    tree, a, b, c = _tree()
    v = np.array([0.3, -0.5, 0.8])
    assert np.allclose(tree.rotation('base_link', 'st').apply(v), a.apply(b.apply(v)))
    assert np.allclose(tree.rotation('st', 'base_link').apply(v), b.inv().apply(a.inv().apply(v)))
    assert np.allclose(tree.rotation('sun', 'st').apply(v), c.inv().apply(a.apply(b.apply(v))))
    assert tree.rotation('base_link', 'nowhere') is None
    assert tree.frames == {'base_link', 'imu', 'st', 'sun'}


def test_a_log_without_tf_static_has_an_empty_tree(tmp_path):
    from tests.builders import write_imu_mcap

    assert not read_static_transforms(write_imu_mcap(tmp_path / 'imu.mcap', 50))


def test_a_transform_that_is_not_a_rotation_is_named(tmp_path):
    from tests.independent_pass import IndependentPass, write_independent_pass

    g = IndependentPass(tracker_frame='st_link', duration_s=20.0)
    g.tracker_mounting = Rotation.identity()
    log = tmp_path / 'p.mcap'
    write_independent_pass(log, g)
    tree = read_static_transforms(log)
    assert tree.edges['st_link'].parent == 'base_link'
    assert np.allclose(tree.rotation('base_link', 'st_link').as_quat(), [0, 0, 0, 1])
    import ingest.static_transforms as st

    bad = {'header': {'frame_id': 'base_link'}, 'child_frame_id': 'x',
           'transform': {'rotation': {'x': 1.0, 'y': 1.0, 'z': 0.0, 'w': 0.0},
                         'translation': {'x': 0, 'y': 0, 'z': 0}}}  # fmt: skip
    with pytest.raises(FormatError, match='unit rotation quaternion from base_link to x'):
        st._transform(log, bad, 0)
