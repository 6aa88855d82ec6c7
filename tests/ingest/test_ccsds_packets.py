"""CCSDS space packets: packets laid out by hand and by ``spacepackets``, read back equal; damage."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ingest.ccsds_framing import frame_packets, frame_packets_reference
from ingest.damage import Damage, Notice
from ingest.errors import FormatError, MissionConfigError
from ingest.inspection import inspect_log
from ingest.log_layout import read_layout
from ingest.read import read_pass
from tests.ingest.packet_builder import (
    IMU_LAYOUT,
    STAR_CSV,
    ImuSample,
    imu_packet,
    primary_header,
    star_packet,
)

T0 = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00 UTC
IMU_OCTETS = 26
STAR_OCTETS = 45


def _samples(n: int) -> list[ImuSample]:
    rng = np.random.default_rng(7)
    return [
        ImuSample(
            T0 + i * 100_000_000,
            tuple(float(np.float32(v)) for v in rng.normal(0, 0.01, 3)),
            i % 4096,
        )
        for i in range(n)
    ]


def _pass_bytes(n: int = 40) -> tuple[bytes, list[ImuSample], list[int]]:
    """Interleaved IMU (10 Hz) and star-tracker (every 4th) packets, and each packet's start."""
    out = bytearray()
    starts = []
    samples = _samples(n)
    for i, s in enumerate(samples):
        starts.append(len(out))
        out += imu_packet(i, s)
        if i % 4 == 0:
            starts.append(len(out))
            out += star_packet(
                i // 4, s.utc_ns + 5_000_000, (0.0, 0.0, np.sin(i / 50), np.cos(i / 50)), 1
            )
    return bytes(out), samples, starts


@pytest.fixture
def layouts(tmp_path: Path):
    (tmp_path / 'layout.toml').write_text(IMU_LAYOUT)
    (tmp_path / 'star.csv').write_text(STAR_CSV)
    return read_layout(tmp_path / 'layout.toml')


def _write(tmp_path: Path, data: bytes, name: str = 'pass.bin') -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def test_packets_laid_out_by_hand_read_back_equal(tmp_path, layouts):
    data, samples, _ = _pass_bytes()
    p = read_pass(_write(tmp_path, data), layouts=layouts)
    assert p.format == 'ccsds' and sorted(p.streams) == ['imu', 'star']
    imu = p['imu']
    # CUC with 16 fine bits resolves 2^-16 s: each time within half of it
    err = imu.t_ns - np.array([s.utc_ns for s in samples])
    assert np.abs(err).max() <= 2**-17 * 1e9
    assert np.array_equal(imu['GYRO'], np.array([s.gyro for s in samples], np.float32))
    # TEMP calibrated: -40 + counts/32 K; the counts kept beside it
    counts = np.array([s.temp_counts for s in samples])
    assert np.array_equal(imu['raw.TEMP'], counts)
    np.testing.assert_allclose(imu['TEMP'], -40.0 + counts / 32.0, rtol=0, atol=1e-12)
    star = p['star']
    assert len(star) == 10
    assert star['Q4'][0] == 1.0 and star['VALID'].tolist() == [1] * 10
    assert abs(int(star.t_ns[1] - star.t_ns[0]) - 400_000_000) <= 2**-16 * 1e9
    assert not [w for w in p.warnings if isinstance(w, Damage)]


def test_cuc_fine_octets_resolve_to_the_ns_the_code_can_hold(tmp_path):
    # CUC 4+3: 2^-24 s = 59.6 ns; the time read back is within half of that
    layout = '[time]\nfine_octets = 3\n[apid.5]\nfields = [["C", "uint", 32], ["F", "uint", 24], ["X", "uint", 8]]\n'
    (tmp_path / 'l.toml').write_text(layout)
    t = T0 + 123_456_789
    tai = t + 37 * 10**9 + 4383 * 86_400 * 10**9
    coarse, rest = divmod(tai, 10**9)
    data = struct.pack('>I', coarse) + round(rest * 2**24 / 10**9).to_bytes(3, 'big') + b'\x07'
    pkt = primary_header(5, 0, len(data)) + data
    p = read_pass(_write(tmp_path, pkt), layouts=read_layout(tmp_path / 'l.toml'))
    assert abs(int(p['apid_5'].t_ns[0]) - t) <= 30


def test_cds_time_codes_of_spacepackets_read_as_it_dates_them(tmp_path):
    sp = pytest.importorskip('spacepackets')
    from spacepackets.ccsds.spacepacket import PacketType, SpacePacket, SpacePacketHeader
    from spacepackets.ccsds.time import CdsShortTimestamp

    stamps = [
        CdsShortTimestamp(24_000 + d, ms) for d, ms in ((0, 0), (1, 43_200_123), (700, 86_399_999))
    ]
    out = b''
    for i, ts in enumerate(stamps):
        payload = struct.pack('>h', -3 * i)
        # data_len is the length field as the standard defines it: data octets − 1
        header = SpacePacketHeader(
            PacketType.TM, 42, i, len(ts.pack()) + len(payload) - 1, sec_header_flag=True
        )
        pkt = SpacePacket(header, ts.pack(), payload)
        out += pkt.pack()
    # spacepackets writes the CDS P-field octet before the T-field: the time code starts at 1
    (tmp_path / 'l.toml').write_text(
        '[time]\ncode = "cds"\nscale = "UTC"\noffset = 1\n[apid.42]\nname = "hk"\n'
        'fields = [["P_FIELD", "uint", 8], ["DAYS", "uint", 16], ["MS", "uint", 32], ["V", "int", 16]]\n'
    )
    p = read_pass(_write(tmp_path, out), layouts=read_layout(tmp_path / 'l.toml'))
    expected = [int(ts.as_datetime().timestamp() * 1000) * 1_000_000 for ts in stamps]
    assert p['hk'].t_ns.tolist() == expected, sp.__version__
    assert p['hk']['V'].tolist() == [0, -3, -6]


def test_gps_seconds_are_19_s_behind_tai(tmp_path):
    layout = '[time]\nfine_octets = 0\nepoch = "1980-01-06T00:00:00"\nscale = "GPS"\n[apid.7]\nfields = [["C", "uint", 32]]\n'
    (tmp_path / 'l.toml').write_text(layout)
    # GPS − UTC = 18 s from 2017-01-01; 1980-01-06 to 2026-01-01 is 16,797 days
    gps_s = 16_797 * 86_400 + 18
    pkt = primary_header(7, 0, 4) + struct.pack('>I', gps_s)
    p = read_pass(_write(tmp_path, pkt), layouts=read_layout(tmp_path / 'l.toml'))
    assert int(p['apid_7'].t_ns[0]) == T0


def test_a_file_cut_anywhere_keeps_every_complete_packet(tmp_path, layouts):
    data, _, starts = _pass_bytes(30)
    ends = [*starts[1:], len(data)]
    rng = np.random.default_rng(3)
    for cut in sorted(rng.choice(np.arange(1, len(data)), 100, replace=False).tolist()):
        path = _write(tmp_path, data[:cut], f'cut{cut}.bin')
        complete = sum(1 for e in ends if e <= cut)
        if complete == 0:
            with pytest.raises(FormatError, match='byte 0'):
                read_pass(path, layouts=layouts)
            continue
        p = read_pass(path, layouts=layouts)
        assert sum(len(s) for s in p.streams.values()) == complete
        damage = [w for w in p.warnings if isinstance(w, Damage)]
        if cut in ends:
            assert damage == []
        else:
            assert len(damage) == 1 and damage[0].offset == max(s for s in starts if s < cut)
            assert 'ends inside a packet' in damage[0].what


def test_flipped_header_bytes_lose_only_the_packet_they_hit(tmp_path, layouts):
    data, _, starts = _pass_bytes(30)
    total = len(starts)
    for k, start in enumerate(starts[1:-1:3], start=1):
        for octet in (0, 1, 4, 5):  # version/APID and length octets
            bad = bytearray(data)
            bad[start + octet] ^= 0xA5
            p = read_pass(_write(tmp_path, bytes(bad), f'f{k}_{octet}.bin'), layouts=layouts)
            read = sum(len(s) for s in p.streams.values())
            assert read >= total - 1, (start, octet)
            if read == total - 1:  # the hit packet is reported, with its offset
                lost = [
                    w
                    for w in p.warnings
                    if f'byte {start}' in str(w) or f'from byte {start}' in str(w)
                ]
                assert lost, [str(w) for w in p.warnings]


def test_sequence_gaps_and_repeats_are_reported_per_apid(tmp_path, layouts):
    s = _samples(10)
    seqs = [0, 1, 2, 5, 6, 6, 7, 8]
    data = b''.join(imu_packet(q, s[i]) for i, q in enumerate(seqs))
    p = read_pass(_write(tmp_path, data), layouts=layouts)
    gaps = [w for w in p.warnings if isinstance(w, Damage)]
    assert len(gaps) == 1 and gaps[0].offset == 3 * IMU_OCTETS
    assert 'APID 100' in gaps[0].what and gaps[0].lost.startswith('2 packets')
    repeats = [w for w in p.warnings if isinstance(w, Notice) and 'repeats' in w.what]
    assert len(repeats) == 1 and f'byte {5 * IMU_OCTETS}' in repeats[0].what
    assert len(p['imu']) == 8


def test_wraparound_of_the_sequence_count_is_no_gap(tmp_path, layouts):
    s = _samples(4)
    data = b''.join(imu_packet(q, s[i]) for i, q in enumerate([16382, 16383, 0, 1]))
    p = read_pass(_write(tmp_path, data), layouts=layouts)
    assert not [w for w in p.warnings if isinstance(w, Damage)]


def test_apids_without_a_layout_are_counted_not_decoded(tmp_path, layouts):
    data, _, _ = _pass_bytes(8)
    foreign = b''.join(primary_header(300, q, 10) + bytes(10) for q in range(3))
    last = imu_packet(8, _samples(9)[8])
    p = read_pass(_write(tmp_path, data + foreign + last), layouts=layouts)
    note = [w for w in p.warnings if 'APID 300' in str(w)]
    assert len(note) == 1 and '3 packets' in str(note[0]) and 'no layout' in str(note[0])
    assert len(p['imu']) == 9


def test_inspect_lists_apids_as_topics(tmp_path, layouts):
    data, _, _ = _pass_bytes(40)
    report = inspect_log(_write(tmp_path, data), layouts=layouts).as_dict()
    topics = {c['topic']: c['count'] for c in report['channels']}
    assert topics == {'imu': 40, 'star': 10}
    assert report['format'] == 'ccsds'


def test_without_a_layout_the_error_says_to_give_one(tmp_path):
    data, _, _ = _pass_bytes(4)
    with pytest.raises(FormatError, match='--layout'):
        read_pass(_write(tmp_path, data))


@pytest.mark.parametrize(
    ('text', 'key'),
    [
        ('[time]\ncode = "cuk"\n', 'time.code'),
        ('[time]\nfine_octets = 5\n', 'time.fine_octets'),
        ('[time]\nepoch = "yesterday"\n', 'time.epoch'),
        ('[apid.4000]\nfields = [["A", "uint", 8]]\n', 'apid.4000'),
        ('[apid.1]\nfields = [["A", "unit", 8]]\n', 'apid.1.fields[0]'),
        ('[apid.1]\nfields = [["A", "float", 16]]\n', 'apid.1.fields[0]'),
        (
            '[apid.1]\nfields = [["A", "uint", 8]]\n[apid.1.calibration.B]\npolynomial = [1.0]\n',
            'apid.1.calibration.B',
        ),
        (
            '[apid.1]\nfields = [["A", "uint", 8]]\n[apid.1.calibration.A]\ntable = [[2, 0.0], [1, 1.0]]\n',
            'apid.1.calibration.A.table',
        ),
        ('[apid.1]\nfield = [["A", "uint", 8]]\n', 'apid.1'),
    ],
)
def test_layout_errors_name_the_key(tmp_path, text, key):
    (tmp_path / 'bad.toml').write_text(text)
    with pytest.raises(MissionConfigError, match=re.escape(f'bad.toml: {key}: expected')):
        read_layout(tmp_path / 'bad.toml')


def test_layout_csv_errors_name_the_line(tmp_path):
    (tmp_path / 'bad.csv').write_text('name, data_type, bit_length\nA, uint, 8\nB, uint, eight\n')
    with pytest.raises(MissionConfigError, match=r'bad\.csv: line 3: expected a bit length'):
        read_layout(tmp_path / 'bad.csv')


def test_a_csv_alone_lays_out_every_apid(tmp_path):
    (tmp_path / 'hk.csv').write_text(
        'name,data_type,bit_length\nSHCOARSE,uint,32\nSHFINE,uint,16\nV,uint(2),8\n'
    )
    pkts = b''.join(
        primary_header(a, 0, 8) + struct.pack('>IHBB', 2_000_000_000, 0, a, 9) for a in (10, 11)
    )
    p = read_pass(_write(tmp_path, pkts), layouts=read_layout(tmp_path / 'hk.csv'))
    assert sorted(p.streams) == ['apid_10', 'apid_11']
    assert p['apid_11']['V'].tolist() == [[11, 9]]


def _header(apid: int, length: int) -> bytes:
    return primary_header(apid, 0, length)


@given(
    st.lists(st.tuples(st.sampled_from([3, 9, 600]), st.integers(1, 24)), min_size=1, max_size=12),
    st.lists(st.tuples(st.integers(0, 400), st.integers(0, 255)), max_size=4),
    st.integers(0, 400),
)
def test_compiled_framing_equals_the_reference(packets, flips, cut):
    data = bytearray()
    for apid, n in packets:
        data += _header(apid, n) + bytes(range(n))
    for at, value in flips:
        if at < len(data):
            data[at] = value
    data = bytes(data[: max(1, len(data) - cut)])
    fixed = {9: 6 + 5}
    fr = frame_packets(np.frombuffer(data, np.uint8), fixed, {3})
    ref_packets, ref_damage = frame_packets_reference(data, fixed, {3})
    assert list(zip(fr.offsets.tolist(), fr.lengths.tolist(), strict=True)) == ref_packets
    got = list(
        zip(fr.damage_start.tolist(), fr.damage_end.tolist(), fr.damage_kind.tolist(), strict=True)
    )
    assert got == ref_damage
    covered = sum(ref[1] for ref in ref_packets) + sum(e - s for s, e, _ in ref_damage)
    assert covered == len(data)  # every octet is in a packet or in a reported region


def test_a_lone_damaged_sequence_count_loses_no_packet(tmp_path, layouts):
    s = _samples(6)
    data = b''.join(imu_packet(q, s[i]) for i, q in enumerate([0, 1, 2, 77, 4, 5]))
    p = read_pass(_write(tmp_path, data), layouts=layouts)
    assert not [w for w in p.warnings if isinstance(w, Damage)]
    notes = [str(w) for w in p.warnings if 'damaged' in str(w)]
    assert notes == [
        f'pass.bin: byte {3 * IMU_OCTETS}: APID 100: sequence count damaged (its neighbours follow)'
    ]


def test_a_directory_of_packet_files_reads_as_one_pass_and_names_the_file(tmp_path, layouts):
    data, _, starts = _pass_bytes(20)
    cut = starts[15]  # a packet boundary: the second file starts with a whole packet
    d = tmp_path / 'passes'
    d.mkdir()
    (d / 'part-000.bin').write_bytes(data[:cut])
    (d / 'part-001.bin').write_bytes(data[cut : len(data) - 3])  # its last packet cut
    p = read_pass(d, layouts=layouts)
    assert len(p['imu']) + len(p['star']) == len(starts) - 1
    damage = [w for w in p.warnings if isinstance(w, Damage)]
    assert len(damage) == 1 and damage[0].path.name == 'part-001.bin'
    assert damage[0].offset == starts[-1] - cut


def test_variable_length_packets_with_an_expanding_array(tmp_path):
    layout = (
        '[apid.9]\nname = "hist"\n'
        'fields = [["C", "uint", 32], ["F", "uint", 16], ["N", "uint", 8], ["BINS", "uint(expand)", 16]]\n'
    )
    (tmp_path / 'l.toml').write_text(layout)
    out = b''
    for seq, n in enumerate((3, 0, 5)):
        body = struct.pack('>IHB', 2_100_000_000 + seq, 0, n) + struct.pack(f'>{n}H', *range(n))
        out += primary_header(9, seq, len(body)) + body
    p = read_pass(_write(tmp_path, out), layouts=read_layout(tmp_path / 'l.toml'))
    assert [list(b) for b in p['hist']['BINS']] == [[0, 1, 2], [], [0, 1, 2, 3, 4]]
    assert p['hist']['N'].tolist() == [3, 0, 5]


def test_a_calibration_table_is_linear_between_its_points_and_held_at_its_ends(tmp_path):
    layout = (
        '[apid.8]\nfields = [["C", "uint", 32], ["F", "uint", 16], ["T", "uint", 16]]\n'
        '[apid.8.calibration.T]\ntable = [[0, 233.15], [1000, 273.15], [3000, 373.15]]\nunit = "K"\n'
    )
    (tmp_path / 'l.toml').write_text(layout)
    counts = [0, 500, 1000, 2000, 3000, 4095]
    out = b''.join(
        primary_header(8, i, 8) + struct.pack('>IHH', 2_100_000_000 + i, 0, c)
        for i, c in enumerate(counts)
    )
    s = read_pass(_write(tmp_path, out), layouts=read_layout(tmp_path / 'l.toml'))['apid_8']
    np.testing.assert_allclose(s['T'], [233.15, 253.15, 273.15, 323.15, 373.15, 373.15], atol=1e-12)
    assert s['raw.T'].tolist() == counts
