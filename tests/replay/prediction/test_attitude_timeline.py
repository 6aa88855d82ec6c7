"""A timeline of legs joined by slews: each leg is its law, each slew joins its ends."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_laws import InertialLaw, nadir_pointing
from replay.prediction.attitude_slews import BangCoastBang
from replay.prediction.attitude_timeline import AttitudeTimeline, Leg, SlewRule
from sensors.orbit import KeplerJ2Orbit
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-06-21T06:00:00')
ORBIT = KeplerJ2Orbit.from_elements(T0, 7_078e3, 0.001, np.radians(98.2), 0.3, 0.4, 0.0)
S = 10**9
TARGET = Rotation.from_euler('zyx', [40, 10, -25], degrees=True)


def _timeline(kind: str) -> AttitudeTimeline:
    legs = [
        Leg('nadir', T0, nadir_pointing(ORBIT)),
        Leg('inertial', T0 + 1200 * S, InertialLaw(TARGET)),
        Leg('nadir again', T0 + 2400 * S, nadir_pointing(ORBIT)),
    ]
    return AttitudeTimeline(legs, SlewRule(kind, np.radians(0.5), np.radians(0.02)))


def _angle(qa, qb):
    return (Rotation.from_quat(qa).inv() * Rotation.from_quat(qb)).magnitude()


@pytest.mark.parametrize('kind', ['eigenaxis', 'smooth'])
def test_legs_are_their_laws_and_slews_join_their_ends(kind):
    tl = _timeline(kind)
    assert tl.names == [
        'nadir',
        'slew nadir → inertial',
        'inertial',
        'slew inertial → nadir again',
        'nadir again',
    ]
    t = T0 + np.arange(0, 3600, 0.5) * S
    t = t.astype(np.int64)
    state, seg = tl.attitude(t), tl.segment(t)
    assert set(seg.tolist()) == {0, 1, 2, 3, 4}
    for k, leg in ((0, tl.legs[0]), (2, tl.legs[1]), (4, tl.legs[2])):
        rows = seg == k
        law = leg.provider.attitude(t[rows])
        assert _angle(state.body_from_gcrf_xyzw[rows], law.body_from_gcrf_xyzw).max() <= 1e-12
    for tr, out, into in zip(tl.transitions, tl.legs, tl.legs[1:], strict=False):
        a = tl.attitude(np.array([tr.start_ns, tr.end_ns]))
        before = out.provider.attitude(np.array([tr.start_ns]))
        after = into.provider.attitude(np.array([tr.end_ns]))
        q_start, _ = tr.slew(np.array([0.0]))
        assert _angle(q_start, before.body_from_gcrf_xyzw).max() <= 1e-12
        assert _angle(a.body_from_gcrf_xyzw[1:], after.body_from_gcrf_xyzw).max() <= 1e-12
        if kind == 'smooth':  # the rates too, at both ends
            _, w = tr.slew(np.array([0.0, (tr.end_ns - tr.start_ns) * 1e-9]))
            np.testing.assert_allclose(w[0], before.omega_body[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(w[1], after.omega_body[0], rtol=0, atol=1e-12)


def test_an_eigenaxis_slew_lasts_the_minimum_for_its_angle():
    tl = _timeline('eigenaxis')
    for tr in tl.transitions:
        minimum = BangCoastBang(tr.angle, np.radians(0.5), np.radians(0.02)).duration
        assert (
            abs((tr.end_ns - tr.start_ns) * 1e-9 - minimum) <= 2e-3
        )  # the fixed point's tolerance
        assert tr.angle > np.radians(10)


def test_the_vectorized_answer_is_the_per_epoch_one():
    tl = _timeline('smooth')
    t = (T0 + np.linspace(-10, 3000, 97) * S).astype(np.int64)
    whole = tl.attitude(t)
    assert np.all(np.isnan(whole.body_from_gcrf_xyzw[t < T0]))
    for k in np.flatnonzero(t >= T0)[::7]:
        one = tl.attitude(t[k : k + 1])
        assert _angle(one.body_from_gcrf_xyzw, whole.body_from_gcrf_xyzw[k : k + 1])[0] <= 1e-12
        np.testing.assert_allclose(one.omega_body[0], whole.omega_body[k], atol=1e-15)


def test_legs_too_close_for_their_slew_or_out_of_order_are_refused_by_name():
    law = nadir_pointing(ORBIT)
    legs = [
        Leg('a', T0, law),
        Leg('b', T0 + 60 * S, InertialLaw(TARGET)),
        Leg('c', T0 + 90 * S, law),
    ]
    with pytest.raises(ValueError, match="slew a → b: expected to end before leg 'c' starts"):
        AttitudeTimeline(legs, SlewRule('eigenaxis', np.radians(0.5), np.radians(0.02)))
    with pytest.raises(ValueError, match="legs 'b' and 'a': expected increasing starts"):
        AttitudeTimeline([Leg('b', T0 + S, law), Leg('a', T0, law)])


def test_the_timeline_as_an_aem_has_a_segment_per_leg_and_slew_that_reads_back(tmp_path):
    from replay.ccsds.aem import read_aem, write_aem
    from replay.prediction.attitude_provider import AemAttitude
    from replay.prediction.attitude_timeline import timeline_aem

    tl = _timeline('smooth')
    t = (T0 + np.arange(0, 3600, 1.0) * S).astype(np.int64)
    path = write_aem(timeline_aem(tl, t, reference_frame='GCRF'), tmp_path / 'predicted.aem')
    aem = read_aem(path)
    assert len(aem.segments) == 5
    assert [s.comments[0].split(':')[0] for s in aem.segments] == tl.names
    back = AemAttitude(aem).attitude(t[5:-5:37])
    want = tl.attitude(t[5:-5:37])
    # the file carries the timeline's own epochs: between them, Hermite on the written rates
    assert _angle(back.body_from_gcrf_xyzw, want.body_from_gcrf_xyzw).max() <= 1e-9
