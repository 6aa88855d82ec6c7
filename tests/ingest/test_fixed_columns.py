"""Vectorized decoding against rosbags' per-message deserializer (an independent decoder)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

from ingest.fixed_columns import decode_fixed
from ingest.fixed_layout import NotFixed, Serialization, plan_layout
from ingest.raw_messages import ChannelInfo, RawBatch

STORE = get_typestore(Stores.ROS2_HUMBLE)
TYPES = [
    'sensor_msgs/msg/Imu',
    'sensor_msgs/msg/MagneticField',
    'geometry_msgs/msg/Vector3Stamped',
    'geometry_msgs/msg/QuaternionStamped',
    'geometry_msgs/msg/Vector3',
    'std_msgs/msg/Header',
]
# ROS strings are NUL-terminated C strings: they cannot hold a NUL character.
ROS_STRINGS = st.text(
    alphabet=st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)), max_size=11
)
CHAN = ChannelInfo(1, '/t', 'cdr', '', '', b'')


def _message(msgtype: str, rng: np.random.Generator, frame_id: str):
    """Build a message object with random values through rosbags' own classes."""
    cls = STORE.types[msgtype]
    fields = STORE.fielddefs[msgtype][1]
    kwargs = {}
    for name, (kind, detail) in fields:
        if kind == 1:  # base
            if detail[0] == 'string':
                kwargs[name] = frame_id
            elif detail[0].startswith('float'):
                kwargs[name] = float(rng.normal())
            else:
                kwargs[name] = int(rng.integers(0, 1000))
        elif kind == 2:
            kwargs[name] = _message(detail, rng, frame_id)
        else:
            kwargs[name] = rng.normal(size=detail[1])
    return cls(**kwargs)


def _batch(raws: list[bytes], gap: int = 0) -> RawBatch:
    buf = b''.join(r + b'\xee' * gap for r in raws)
    sizes = np.array([len(r) for r in raws], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes + gap)[:-1]]).astype(np.int64)
    n = len(raws)
    z = np.zeros(n, dtype=np.int64)
    return RawBatch(CHAN, z, z, z, np.frombuffer(buf, np.uint8), offsets, sizes)


def _ref_leaf(obj, path: str):
    for part in path.split('.'):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize('msgtype', TYPES)
@given(
    seed=st.integers(0, 2**32 - 1),
    frames=st.lists(ROS_STRINGS, min_size=1, max_size=4),
    gap=st.integers(0, 5),
)
def test_vectorized_equals_rosbags_per_message(
    msgtype: str, seed: int, frames: list[str], gap: int
):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    objs = [_message(msgtype, rng, frames[i % len(frames)]) for i in range(n)]
    raws = [bytes(STORE.serialize_cdr(o, msgtype)) for o in objs]
    layout = plan_layout(STORE.fielddefs, msgtype, Serialization.CDR)
    cols, strings = decode_fixed(_batch(raws, gap), layout, layout.leaves, strings='all')
    for leaf in layout.leaves:
        ref = np.array([_ref_leaf(o, leaf.path) for o in objs])
        np.testing.assert_array_equal(cols[leaf.path], ref.reshape(cols[leaf.path].shape))
    if layout.string_path:
        assert strings.tolist() == [_ref_leaf(o, layout.string_path) for o in objs]


@pytest.mark.parametrize('msgtype', ['sensor_msgs/msg/Imu', 'geometry_msgs/msg/Vector3Stamped'])
def test_ros1_vectorized_equals_rosbags(msgtype: str):
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    rng = np.random.default_rng(3)
    objs = [_message(msgtype, rng, 'f' * (i % 5)) for i in range(25)]
    raws = [bytes(STORE.cdr_to_ros1(STORE.serialize_cdr(o, msgtype), msgtype)) for o in objs]
    layout = plan_layout(ros1.fielddefs, msgtype, Serialization.ROS1)
    cols, _ = decode_fixed(_batch(raws), layout, layout.leaves)
    for leaf in layout.leaves:
        if leaf.path == 'header.seq':
            continue
        ref = np.array([_ref_leaf(ros1.deserialize_ros1(r, msgtype), leaf.path) for r in raws])
        np.testing.assert_array_equal(cols[leaf.path], ref.reshape(cols[leaf.path].shape))


def test_types_with_sequences_are_not_fixed():
    with pytest.raises(NotFixed, match='sequence'):
        plan_layout(STORE.fielddefs, 'sensor_msgs/msg/JointState', Serialization.CDR)
    with pytest.raises(NotFixed, match='more than one string'):
        plan_layout(STORE.fielddefs, 'rcl_interfaces/msg/Log', Serialization.CDR)


def test_the_fast_path_reports_the_frame_id_it_skips(tmp_path):
    """A stamped message read on the fixed-layout path still says its header.frame_id (a
    local variable once shadowed the ``strings`` mode, and the frame was lost)."""
    from ingest.read import read_pass
    from tests.builders import write_imu_mcap

    path = write_imu_mcap(tmp_path / 'imu.mcap', 500)
    stream = read_pass(path, ['/imu/data'], {'/imu/data': ['angular_velocity']}).streams[
        '/imu/data'
    ]
    assert stream.frame_ids == ('imu_link',)
