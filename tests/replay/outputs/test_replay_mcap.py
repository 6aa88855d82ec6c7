"""``replay.mcap`` read back by the mcap library and decoded with the embedded protobuf schemas.

The frame convention is checked physically: a recorded sun-sensor reading (body axes), turned
by the ``gcrf`` → ``body`` transform as Foxglove applies it (child to parent), must point at
the Sun; the predicted body's +z must point at the Earth's centre (the nadir law).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from sensors.cones import angle_between
from sensors.ephemerides import sun_position_gcrf

pytestmark = pytest.mark.slow

FOXGLOVE = {
    '/tf': 'foxglove.FrameTransforms',
    '/tf_static': 'foxglove.FrameTransforms',
    '/attitude/reconstructed': 'foxglove.PoseInFrame',
    '/attitude/predicted': 'foxglove.PoseInFrame',
    '/attitude/onboard': 'foxglove.PoseInFrame',
    '/events': 'foxglove.Log',
    '/expected_outages': 'foxglove.Log',
}


@pytest.fixture(scope='module')
def decoded(planted):
    _, _, written = planted
    by_topic = defaultdict(list)
    with open(written['mcap'], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        last = -1
        backwards = 0
        for schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=False):
            backwards += message.log_time < last
            last = message.log_time
            by_topic[channel.topic].append((message.log_time, schema.name, proto))
    return summary, by_topic, backwards


def test_indexed_zstd_and_in_log_time_order(decoded):
    summary, by_topic, backwards = decoded
    assert summary is not None and summary.chunk_indexes
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    assert summary.statistics.message_count == sum(len(v) for v in by_topic.values())
    assert backwards == 0  # written in one global log-time order
    for channel in summary.channels.values():
        assert channel.message_encoding == 'protobuf'
        assert summary.schemas[channel.schema_id].encoding == 'protobuf'


def test_every_message_decodes_with_its_schema(planted, decoded):
    res, _, _ = planted
    _, by_topic, _ = decoded
    for topic, name in FOXGLOVE.items():
        if topic in by_topic:
            assert {s for _, s, _ in by_topic[topic]} == {name}, topic
    assert len(by_topic['/tf']) == res.fi.t_ns.size
    assert len(by_topic['/attitude/reconstructed']) == res.fi.t_ns.size
    assert len(by_topic['/gyro_bias']) == res.fi.t_ns.size
    residual_topics = {t for t in by_topic if t.startswith('/residuals/')}
    assert residual_topics == {'/residuals/' + n for n in res.record.innovations}
    for name, innovations in res.record.innovations.items():
        seen = res.record.decision[name] >= 0
        got = np.array([[p.x, p.y, p.z] for _, _, p in by_topic['/residuals/' + name]])
        np.testing.assert_allclose(got, innovations[seen], rtol=0, atol=0)
        t = np.array(
            [
                p.timestamp.seconds * 10**9 + p.timestamp.nanos
                for _, _, p in by_topic['/residuals/' + name]
            ]
        )
        np.testing.assert_array_equal(t, res.fi.t_ns[seen])
    for key in res.comparisons:
        errs = by_topic[f'/attitude/error/{key}']
        angle = np.array([p.angle_deg for _, _, p in errs])
        np.testing.assert_allclose(angle, np.degrees(res.comparisons[key].angle), rtol=1e-12)


def test_events_are_logs_at_their_start(planted, decoded):
    res, _, _ = planted
    _, by_topic, _ = decoded
    logs = by_topic['/events']
    assert len(logs) == len(res.events) >= 4
    assert sorted((p.name, t) for t, _, p in logs) == sorted(
        (e.kind, e.start_ns) for e in res.events
    )
    # Level names from the embedded schema's own enum, not from the SDK that wrote them.
    enum = logs[0][2].DESCRIPTOR.fields_by_name['level'].enum_type
    levels = {p.name: enum.values_by_number[p.level].name for _, _, p in logs}
    assert levels['bias_step'] == 'ERROR'  # an alarm
    assert levels['stuck_sensor'] == 'WARNING'
    assert len(by_topic['/expected_outages']) == len(res.expected_outages)


def _transforms(by_topic, child):
    t, q = [], []
    for log_time, _, msg in by_topic['/tf']:
        for tr in msg.transforms:
            if tr.child_frame_id == child:
                assert tr.parent_frame_id == 'gcrf'
                t.append(log_time)
                q.append([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w])
    return np.array(t), np.array(q)


def test_reconstructed_frame_turns_the_sun_sensor_reading_onto_the_sun(planted, decoded):
    res, _, _ = planted
    _, by_topic, _ = decoded
    t_tf, q_tf = _transforms(by_topic, 'body')
    t_sun, v_sun = res.inputs.values('sun')
    k = np.searchsorted(t_tf, t_sun)
    assert np.array_equal(t_tf[k], t_sun)
    # Foxglove maps child (body) coordinates into the parent (gcrf) with the rotation.
    seen_gcrf = Rotation.from_quat(q_tf[k]).apply(v_sun[:, :3])
    r, _ = res.inputs.orbit.state_gcrf(t_sun)
    err = np.degrees(angle_between(seen_gcrf, sun_position_gcrf(t_sun) - r))
    print(f'\nsun reading through /tf: median {np.median(err):.3f} deg, max {err.max():.3f} deg')
    # The sensor's noise (σ per component of the unit vector), not a convention: the
    # conjugate rotation would put the reading tens of degrees off.
    sigma = np.degrees(next(s.sigma for s in res.inputs.sensors if s.name == 'sun'))
    assert np.median(err) < 2 * sigma and err.max() < 6 * sigma


def test_predicted_body_z_points_at_the_earth_centre(planted, decoded):
    res, _, _ = planted
    _, by_topic, _ = decoded
    t, q = _transforms(by_topic, 'body_predicted')
    z_gcrf = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    r, _ = res.inputs.orbit.state_gcrf(t)
    assert np.degrees(angle_between(z_gcrf, -r)).max() < 1e-6
    poses = by_topic['/attitude/predicted']
    o = poses[100][2].pose.orientation
    np.testing.assert_allclose([o.x, o.y, o.z, o.w], q[100], atol=0)


def test_star_tracker_frame_is_static_along_its_boresight(planted, decoded):
    res, _, _ = planted
    _, by_topic, _ = decoded
    ((t, _, msg),) = by_topic['/tf_static']
    (tr,) = [tr for tr in msg.transforms if tr.child_frame_id == 'star_tracker']
    assert tr.parent_frame_id == 'body' and t == res.fi.t_ns[0]
    z = Rotation.from_quat([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w]).apply(
        [0, 0, 1]
    )
    spec = next(s for s in res.inputs.sensors if s.name == 'star_tracker')
    np.testing.assert_allclose(
        z, np.asarray(spec.boresight) / np.linalg.norm(spec.boresight), atol=1e-12
    )
