"""Row-wise protobuf encoding against the protobuf library's own parser and varint encoder."""

from __future__ import annotations

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.internal import encoder

from replay.outputs.protobuf_rows import _varint, encode_rows, timestamp_columns


def _pool(schema_data: bytes, name: str):
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(f)
    desc = pool.FindMessageTypeByName(name)
    return desc, message_factory.GetMessageClass(desc)


def test_varints_are_the_library_s():
    rng = np.random.default_rng(0)
    edges = [0, 1, 127, 128, 16383, 16384, 2**31 - 1, 2**32, 2**56 - 1, 2**56, 2**63 - 1, 2**64 - 1]
    values = np.array(edges + rng.integers(0, 2**62, 200).tolist(), dtype=np.uint64)
    data, used = _varint(values)  # each row's bytes, and how many of them are its varint
    for v, row, n in zip(values.tolist(), data, used.tolist(), strict=True):
        assert bytes(row[:n]) == encoder._VarintBytes(v), v


def test_frame_transforms_with_optional_elements_parse_back():
    from foxglove.messages import FrameTransforms

    desc, cls = _pool(FrameTransforms.get_schema().data, 'foxglove.FrameTransforms')
    n = 500
    rng = np.random.default_rng(1)
    t = 1_782_021_600_000_000_000 + np.sort(rng.integers(0, 10**12, n))
    q = rng.normal(size=(2, n, 4))
    present = rng.random(n) < 0.3

    def element(child, k, mask):
        return (mask, {
            'timestamp': timestamp_columns(t), 'parent_frame_id': 'gcrf', 'child_frame_id': child,
            'translation': {'x': 0.0, 'y': 0.0, 'z': 0.0},
            'rotation': {a: q[k, :, i] for i, a in enumerate('xyzw')},
        })  # fmt: skip

    rows = encode_rows(
        desc,
        {'transforms': [element('body', 0, np.ones(n, bool)), element('other', 1, present)]},
        n,
    )
    for i, raw in enumerate(rows):
        m = cls.FromString(raw)
        assert [tr.child_frame_id for tr in m.transforms] == ['body', 'other'][
            : 1 + int(present[i])
        ]
        for k, tr in enumerate(m.transforms):
            assert tr.timestamp.seconds * 10**9 + tr.timestamp.nanos == t[i]
            assert [tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w] == q[k, i].tolist()
        # and the library reads back exactly what it would have written itself
        assert cls.FromString(m.SerializeToString()) == m


def test_strings_per_row_enums_and_floats():
    from foxglove.messages import Log

    desc, cls = _pool(Log.get_schema().data, 'foxglove.Log')
    n = 40
    levels = np.arange(n) % 5 + 1
    names = np.array(['bias_step', 'stuck_sensor', 'é ünïcode'])[np.arange(n) % 3]
    t = np.arange(n, dtype=np.int64) * 10**9 + 7
    rows = encode_rows(
        desc,
        {
            'timestamp': timestamp_columns(t),
            'level': levels,
            'name': names,
            'message': 'same text',
            'line': np.arange(n),
        },
        n,
    )
    for i, raw in enumerate(rows):
        m = cls.FromString(raw)
        assert (m.level, m.name, m.message, m.line) == (levels[i], names[i], 'same text', i)
        assert m.timestamp.nanos == 7


def test_what_it_does_not_encode_is_refused():
    from foxglove.messages import Log

    desc, _ = _pool(Log.get_schema().data, 'foxglove.Log')
    with pytest.raises(ValueError, match='negative'):
        encode_rows(desc, {'level': np.array([-1])}, 1)
    with pytest.raises(KeyError, match='nope'):
        encode_rows(desc, {'nope': np.array([1])}, 1)


def test_rows_laid_out_in_blocks_are_the_rows_laid_out_at_once(monkeypatch):
    """Blocks of 7 rows: varints narrow in one block and wide in the next, masks, one-for-all."""
    from foxglove.messages import FrameTransforms

    from replay.outputs import protobuf_rows

    desc, cls = _pool(FrameTransforms.get_schema().data, 'foxglove.FrameTransforms')
    n = 47  # six full blocks and a short one
    rng = np.random.default_rng(2)
    t = np.where(np.arange(n) < 20, np.arange(n), 2**40 + np.arange(n) * 10**9)  # varint widths
    present = rng.random(n) < 0.5
    rotation = {a: rng.normal(size=n) for a in 'xyzw'}
    element = {
        'timestamp': timestamp_columns(t), 'parent_frame_id': 'gcrf',
        'child_frame_id': np.array(['a', 'bb', 'ccc'])[np.arange(n) % 3],
        'translation': {'x': 0.0, 'y': 1.5, 'z': 0.0}, 'rotation': rotation,
    }  # fmt: skip
    columns = {'transforms': [(np.ones(n, bool), element), (present, element)]}
    whole = encode_rows(desc, columns, n)
    monkeypatch.setattr(protobuf_rows, 'BLOCK_ROWS', 7)
    blocks = encode_rows(desc, columns, n)
    assert blocks == whole
    for i, raw in enumerate(blocks):
        m = cls.FromString(raw)
        assert len(m.transforms) == 1 + int(present[i])
        tr = m.transforms[-1]
        assert tr.timestamp.seconds * 10**9 + tr.timestamp.nanos == t[i]
        assert tr.child_frame_id == 'abc'[i % 3] * (1 + i % 3)
        assert tr.rotation.w == rotation['w'][i] and tr.translation.y == 1.5
