"""Official rosbag2 test bags (ros2/rosbag2): counts against metadata, values upstream asserts."""

from __future__ import annotations

from pathlib import Path

import pytest

from ingest.errors import FormatError, MissingTypeError
from ingest.inspection import inspect_log
from ingest.read import read_pass
from ingest.rosbag2_reader import Rosbag2Reader, count_by_topic
from ingest.sniff import open_log
from tests.conftest import data_path

ROOT = data_path('rosbag2-official')
BAG_DIRS = sorted(
    {p.parent for p in ROOT.rglob('metadata.yaml')}
    | {p for p in ROOT.rglob('multiple_files') if p.is_dir()}
)
GOOD_DIRS = [d for d in BAG_DIRS if d.name != 'wrong_rmw_test']
BARE = sorted((ROOT / 'rosbag2_cpp/test/rosbag2_cpp/bags').iterdir())


def _id(p: Path) -> str:
    return str(p.relative_to(ROOT))


def test_every_bag_directory_is_here():
    assert len([d for d in BAG_DIRS if (d / 'metadata.yaml').exists()]) == 21
    assert len(BAG_DIRS) == 23  # and the two reindex cases without metadata
    assert len(BARE) == 4


@pytest.mark.parametrize('bag', GOOD_DIRS, ids=_id)
def test_counts_equal_the_metadata(bag: Path):
    with Rosbag2Reader(bag) as reader:
        counts = count_by_topic(reader.iter_batches())
        expected = {k: v for k, v in reader.expected_counts.items() if v}
        assert counts == expected
        assert not reader.check_counts(counts)


def test_the_eight_bags_rosbags_reads_empty_are_read_in_full():
    # rosbags 0.11.9 yields 0 messages from these (QoS text differs between metadata and storage).
    names = [
        'mcap/talker',
        'sqlite3/talker',
        'mcap/convert_a',
        'sqlite3/convert_a',
        'sqlite3/convert_b',
        'transport/test/resources/mcap/rewriter_a',
        'transport/test/resources/sqlite3/rewriter_a',
        'transport/test/resources/sqlite3/rewriter_b',
    ]
    found = [
        d
        for d in GOOD_DIRS
        if any(_id(d).endswith(n.split('/', 1)[-1]) and n.split('/')[0] in _id(d) for n in names)
    ]
    assert len(found) >= 8
    for bag in found:
        with Rosbag2Reader(bag) as reader:
            assert (
                sum(count_by_topic(reader.iter_batches()).values())
                == sum(reader.expected_counts.values())
                > 0
            )


@pytest.mark.parametrize('bare', BARE, ids=lambda p: p.name)
def test_bare_storage_files_read_with_the_storage_counts(bare: Path):
    with open_log(bare) as reader:
        counts = count_by_topic(reader.iter_batches())
        assert counts == {k: v for k, v in reader.expected_counts.items() if v}
        assert (
            sum(counts.values())
            == {
                'only_services.mcap': 12,
                'only_topics.mcap': 7,
                'topics_and_services.mcap': 13,
                'topics_and_services.db3': 13,
            }[bare.name]
        )


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_cdr_test_span_and_counts_match_ros2_bag_info(storage: str):
    report = inspect_log(ROOT / 'rosbag2_tests/resources' / storage / 'cdr_test')
    assert report.start_ns == 1586406456763032325
    assert report.end_ns == 1586406456914169506
    assert report.end_ns - report.start_ns == 151137181  # 0.151137181 s
    counts = {c.topic: (c.schema, c.count) for c in report.channels}
    assert counts == {
        '/test_topic': ('test_msgs/msg/BasicTypes', 3),
        '/array_topic': ('test_msgs/msg/Arrays', 4),
    }


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_talker_says_hello_world(storage: str):
    p = read_pass(ROOT / 'rosbag2_py/test/resources' / storage / 'talker', ['/topic'])
    assert p['/topic']['data'].tolist() == [f'Hello, world! {i}' for i in range(10)]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_wrong_format_bag_gives_a_clear_error(storage: str):
    with pytest.raises(
        FormatError,
        match=r"metadata.yaml: expected serialization format cdr for topic '.*', found 'wrong_format'",
    ):
        Rosbag2Reader(ROOT / 'rosbag2_tests/resources' / storage / 'wrong_rmw_test')


def test_split_bag_reads_all_five_files_in_order():
    p = read_pass(ROOT / 'rosbag2_py/test/resources/mcap/wbag')
    assert sum(len(s) for s in p.streams.values()) == 6074
    assert len(p.streams) == 8
    for s in p.streams.values():
        assert bool((s.t_ns[1:] >= s.t_ns[:-1]).all())


def test_service_events_decode_from_the_srv_definition():
    p = read_pass(ROOT / 'rosbag2_tests/resources/mcap/bag_with_topics_and_service_events')
    ev = p['/test_service1/_service_event']
    assert len(ev) == 4
    # ServiceEventInfo.event_type: 0 REQUEST_SENT .. 3 RESPONSE_RECEIVED
    assert set(ev['info.event_type'].tolist()) <= {0, 1, 2, 3}
    assert ev['info.client_gid'].shape == (4, 16)


def test_missing_type_names_the_type():
    # The sqlite3 convert_a bag embeds no definitions and test_msgs is not a standard package.
    with pytest.raises(
        MissingTypeError,
        match=r"topic 'b_basictypes': expected a definition of message type 'test_msgs/msg/BasicTypes'",
    ):
        read_pass(ROOT / 'rosbag2_py/test/resources/sqlite3/convert_a', ['b_basictypes'])


def test_user_supplied_definitions_fill_the_gap(tmp_path: Path):
    msg = tmp_path / 'test_msgs' / 'msg'
    msg.mkdir(parents=True)
    (msg / 'Empty.msg').write_text('')
    mcap_twin = read_pass(ROOT / 'rosbag2_py/test/resources/mcap/convert_a', ['b_basictypes'])
    # Take the definition the mcap twin embeds and hand it over as a user .msg file.
    with open_log(ROOT / 'rosbag2_py/test/resources/mcap/convert_a') as reader:
        chan = next(c for c in reader.channels.values() if c.topic == 'b_basictypes')
    (msg / 'BasicTypes.msg').write_bytes(chan.schema_data)
    p = read_pass(
        ROOT / 'rosbag2_py/test/resources/sqlite3/convert_a', ['b_basictypes'], types=[tmp_path]
    )
    a, b = p['b_basictypes'], mcap_twin['b_basictypes']
    assert len(a) == len(b) > 0
    for key in b.columns:
        assert a[key].tolist() == b[key].tolist()


def test_every_bag_inspects():
    for bag in GOOD_DIRS + BARE:
        report = inspect_log(bag)
        assert report.format in ('rosbag2', 'mcap')
