"""Attitude timelines from TOML: eclipse triggers against DE421 and a shadow cone written here;
the replay compares leg by leg and finds the leg that was never flown."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from ingest.errors import MissionConfigError
from replay.analysis.mission_tables import law_provider
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.analysis.timeline_plan import read_timeline
from replay.ccsds.aem import read_aem
from replay.outputs.output_set import check_output_set
from replay.outputs.replay_outputs import summary, write_outputs
from replay.simulation.pass_writer import write_pass
from sensors.orbit import KeplerJ2Orbit
from sensors.timescales import tt_jd2_from_utc_ns, utc_ns_from_iso

T0 = utc_ns_from_iso('2026-03-10T00:00:00')
ORBIT = KeplerJ2Orbit.from_elements(T0, 6_978e3, 0.001, np.radians(51.6), 1.0, 0.4, 0.0)
S = 10**9
R_EARTH = 6_378_137.0


def _laws(path):
    return lambda table, where: law_provider(table, path, where, ORBIT)[1]


def _jpl_dark(t_ns):
    """The Sun's centre behind the Earth's disc seen from the spacecraft, DE421's Sun."""
    de421 = pytest.importorskip('de421')
    ephem = pytest.importorskip('jplephem.ephem')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        jpl = ephem.Ephemeris(de421)
    tt1, tt2 = tt_jd2_from_utc_ns(t_ns)
    moon = jpl.position('moon', tt1, tt2)
    earth = jpl.position('earthmoon', tt1, tt2) - moon * jpl.earth_share
    sun = (jpl.position('sun', tt1, tt2) - earth).T * 1e3
    r, _ = ORBIT.state_gcrf(t_ns)
    to_sun, to_earth = sun - r, -r
    cos = np.einsum('ij,ij->i', to_sun, to_earth) / (
        np.linalg.norm(to_sun, axis=1) * np.linalg.norm(to_earth, axis=1)
    )
    earth_radius = np.arcsin(R_EARTH / np.linalg.norm(to_earth, axis=1))
    return np.arccos(np.clip(cos, -1, 1)) < earth_radius


def _edge(state, t_ns, to):
    """The first epoch of ``t_ns`` where the boolean ``state`` turns ``to``, bisected to 1 ms."""
    on = state(t_ns)
    k = np.flatnonzero((~on[:-1] & on[1:]) if to else (on[:-1] & ~on[1:]))[0]
    lo, hi = int(t_ns[k]), int(t_ns[k + 1])
    while hi - lo > 1_000_000:
        mid = (lo + hi) // 2
        if bool(state(np.array([mid]))[0]) == to:
            hi = mid
        else:
            lo = mid
    return hi


def _first_edge(after_ns, entry):
    return _edge(_jpl_dark, after_ns + np.arange(0, 3 * 6000) * S, entry)


TIMELINE = """
[slew]
kind = "smooth"
max_rate_deg_s = 0.5
max_accel_deg_s2 = 0.02

[[leg]]
name = "nadir"
law = "nadir"
start = "2026-03-10T00:00:00Z"

[[leg]]
name = "eclipse"
law = "inertial"
body_from_gcrf = [0.0, 0.0, 0.0, 1.0]
trigger = "eclipse_entry"

[[leg]]
name = "nadir after"
law = "nadir"
trigger = "eclipse_exit"
after_s = 60.0
"""


def test_eclipse_triggers_fall_where_an_independent_shadow_says(tmp_path):
    (tmp_path / 't.toml').write_text(TIMELINE)
    tl = read_timeline(tmp_path / 't.toml', ORBIT, _laws(tmp_path / 't.toml'))
    entry = _first_edge(T0, entry=True)
    exit_ = _first_edge(entry, entry=False)
    print(
        f'eclipse entry {(tl.legs[1].start_ns - entry) * 1e-9:+.4f} s, exit {(tl.legs[2].start_ns - 60 * S - exit_) * 1e-9:+.4f} s from DE421'
    )
    assert abs(tl.legs[1].start_ns - entry) <= 0.1 * S
    assert abs(tl.legs[2].start_ns - 60 * S - exit_) <= 0.1 * S


TOULOUSE = (43.56, 1.48, 150.0, 5.0)  # latitude, longitude deg, height m, mask deg


def _skyfield_elevation(t_ns):
    """The spacecraft's elevation at Toulouse by skyfield's WGS84 site and its own Earth model."""
    from datetime import UTC, datetime

    api = pytest.importorskip('skyfield.api')
    ts = api.load.timescale(builtin=True)
    t = ts.from_datetimes(
        [
            datetime.fromtimestamp(int(x) // S, UTC).replace(microsecond=int(x) % S // 1000)
            for x in t_ns
        ]
    )
    site = api.wgs84.latlon(TOULOUSE[0], TOULOUSE[1], elevation_m=TOULOUSE[2])
    r, _ = ORBIT.state_gcrf(np.asarray(t_ns))
    seen = r.T - site.at(t).position.m  # GCRS, metres
    local = np.einsum('ij...,j...->i...', site.rotation_at(t), seen)
    return np.degrees(np.arctan2(local[2], np.hypot(local[0], local[1])))


def _skyfield_edge(after_ns, rising):
    def up(t_ns):
        return _skyfield_elevation(t_ns) >= TOULOUSE[3]

    return _edge(up, after_ns + np.arange(0, 86_400) * S, rising)


def test_station_triggers_fall_where_skyfield_puts_the_pass(tmp_path):
    station = (
        f'station = {{ latitude_deg = {TOULOUSE[0]}, longitude_deg = {TOULOUSE[1]}, '
        f'height_m = {TOULOUSE[2]}, min_elevation_deg = {TOULOUSE[3]} }}\n'
    )
    (tmp_path / 't.toml').write_text(
        '[[leg]]\nname = "nadir"\nlaw = "nadir"\nstart = "2026-03-10T00:00:00Z"\n'
        '[[leg]]\nname = "downlink"\nlaw = "nadir"\ntrigger = "station_rise"\n' + station
        + '[[leg]]\nname = "after"\nlaw = "nadir"\ntrigger = "station_set"\n' + station
    )  # fmt: skip
    tl = read_timeline(tmp_path / 't.toml', ORBIT, _laws(tmp_path / 't.toml'))
    rise = _skyfield_edge(T0, rising=True)
    set_ = _skyfield_edge(rise, rising=False)
    print(
        f'station rise {(tl.legs[1].start_ns - rise) * 1e-9:+.4f} s, set {(tl.legs[2].start_ns - set_) * 1e-9:+.4f} s from skyfield; pass {(set_ - rise) * 1e-9:.0f} s'
    )
    assert abs(tl.legs[1].start_ns - rise) <= 0.1 * S
    assert abs(tl.legs[2].start_ns - set_) <= 0.1 * S


@pytest.mark.parametrize(
    ('edit', 'key'),
    [
        (('kind = "smooth"', 'kind = "quick"'), '[slew] kind'),
        (('law = "inertial"', 'law = "sideways"'), '[[leg]] 2 (eclipse) law'),
        (('trigger = "eclipse_entry"', 'trigger = "noon"'), '[[leg]] 2 (eclipse) trigger'),
        (('trigger = "eclipse_entry"', 'trigger = "station_rise"'), '[[leg]] 2 (eclipse) station'),
        (
            (
                'trigger = "eclipse_entry"',
                'trigger = "station_set"\nstation = { latitude_deg = 95.0, longitude_deg = 0.0 }',
            ),
            '[[leg]] 2 (eclipse) station.latitude_deg',
        ),
        (
            ('body_from_gcrf = [0.0, 0.0, 0.0, 1.0]', 'body_from_gcrf = [0.0, 0.0, 0.5, 1.0]'),
            '[[leg]] 2 (eclipse) body_from_gcrf',
        ),
        (('trigger = "eclipse_entry"', 'start = "2026-03-09T00:00:00Z"'), '[[leg]]'),
    ],
)
def test_timeline_errors_name_the_leg_and_key(tmp_path, edit, key):
    (tmp_path / 't.toml').write_text(TIMELINE.replace(*edit))
    with pytest.raises(MissionConfigError, match=re.escape(f't.toml: {key}: expected')):
        read_timeline(tmp_path / 't.toml', ORBIT, _laws(tmp_path / 't.toml'))


@pytest.mark.slow
def test_the_replay_compares_leg_by_leg_and_names_the_leg_never_flown(tmp_path):
    mcap, mission, _ = write_pass(
        'leo', tmp_path / 'leo.mcap', duration_s=1800.0, planted=(), seed=2
    )
    text = mission.read_text()
    flown = tmp_path / 'flown.toml'  # nadir throughout, as the leo pass flies
    flown.write_text('[[leg]]\nname = "nadir"\nlaw = "nadir"\nstart = "2026-06-21T06:00:00Z"\n'
                     '[[leg]]\nname = "nadir 2"\nlaw = "nadir"\nstart = "2026-06-21T06:10:00Z"\n')  # fmt: skip
    missed = tmp_path / 'missed.toml'  # an inertial leg the spacecraft never flew
    missed.write_text(
        flown.read_text().replace(
            'name = "nadir 2"\nlaw = "nadir"',
            'name = "stare"\nlaw = "inertial"\nbody_from_gcrf = [0.0, 0.0, 0.0, 1.0]',
        )
    )
    results = {}
    for name in ('flown', 'missed'):
        m = tmp_path / f'{name}.mission.toml'
        m.write_text(
            text.replace('[prediction]\nlaw = "nadir"', f'[prediction]\ntimeline = "{name}.toml"')
        )
        results[name] = run_replay(load_replay_inputs(mcap, m))
    nadir = run_replay(load_replay_inputs(mcap, mission))
    a, b = nadir.comparisons['prediction'], results['flown'].comparisons['prediction']
    assert np.abs(a.angle - b.angle).max() <= 1e-12  # two nadir legs are the nadir law
    doc = summary(results['flown'])
    jsonschema = pytest.importorskip('jsonschema')
    schema = json.loads(
        (Path(__file__).resolve().parents[3] / 'docs' / 'summary.schema.json').read_text()
    )
    jsonschema.Draft202012Validator(schema).validate(doc)
    assert [leg['name'] for leg in doc['timeline']] == ['nadir', 'slew nadir → nadir 2', 'nadir 2']
    assert doc['timeline'][2]['settling_s'] == 0.0 and doc['timeline'][2]['start_utc'].startswith(
        '2026-06-21T06:10:00'
    )
    assert not [e for e in results['flown'].events if e.kind == 'transition_missed']
    written = write_outputs(results['flown'], tmp_path / 'out')
    # a slew between identical legs takes no time: two segments, one per leg
    assert len(read_aem(written['predicted_aem']).segments) == 2
    assert check_output_set(tmp_path / 'out') == []
    assert 'predicted.aem' in json.loads((tmp_path / 'out' / 'manifest.json').read_text())['files']
    # the legs in replay.mcap, one log message at each planned start, and in the layout
    from mcap.reader import make_reader

    from replay.outputs.foxglove_layout import named_topics

    with open(written['mcap'], 'rb') as f:
        stamps = [m.log_time for _, _, m in make_reader(f).iter_messages(topics=['/timeline'])]
    assert stamps == [leg['start_ns'] for leg in doc['timeline']]
    layout = json.loads((tmp_path / 'out' / 'foxglove-layout.json').read_text())
    assert '/timeline' in named_topics(layout)
    missed_events = [e for e in results['missed'].events if e.kind == 'transition_missed']
    assert len(missed_events) == 1 and "'stare'" in missed_events[0].message
    assert missed_events[0].severity.name == 'ALARM'


def _three_legs(
    orbit, t0_ns: int, late_s: float, rate_deg_s: float = 0.5, accel_deg_s2: float = 0.02
):
    from scipy.spatial.transform import Rotation

    from replay.prediction.attitude_laws import InertialLaw, nadir_pointing
    from replay.prediction.attitude_timeline import AttitudeTimeline, Leg, SlewRule

    nadir = nadir_pointing(orbit)
    at = np.array([t0_ns + 660 * S])
    stare = Rotation.from_rotvec(np.radians([12.0, -15.0, 8.0])) * Rotation.from_quat(
        nadir.attitude(at).body_from_gcrf_xyzw[0]
    )
    legs = [
        Leg('nadir', t0_ns, nadir, 'NADIR'),
        Leg('stare', t0_ns + 600 * S, InertialLaw(stare), 'STARE'),
        Leg('nadir back', t0_ns + 1200 * S + round(late_s * 1e9), nadir, 'NADIR'),
    ]
    rule = SlewRule('eigenaxis', np.radians(rate_deg_s), np.radians(accel_deg_s2))
    return AttitudeTimeline(legs, rule), stare


def _plan_toml(stare) -> str:
    q = ', '.join(repr(float(x)) for x in stare.as_quat())
    return (
        '[slew]\nkind = "eigenaxis"\nmax_rate_deg_s = 0.5\nmax_accel_deg_s2 = 0.02\n'
        '[[leg]]\nname = "nadir"\nlaw = "nadir"\nmode = "NADIR"\nstart = "2026-06-21T06:00:00Z"\n'
        f'[[leg]]\nname = "stare"\nlaw = "inertial"\nmode = "STARE"\nbody_from_gcrf = [{q}]\n'
        'start = "2026-06-21T06:10:00Z"\n'
        '[[leg]]\nname = "nadir back"\nlaw = "nadir"\nmode = "NADIR"\nstart = "2026-06-21T06:20:00Z"\n'
    )


def _replay_against_the_plan(tmp_path, mcap, mission, stare):
    """The flown pass replayed against the three-leg plan at 0.5°/s and 0.02°/s²."""
    (tmp_path / 'plan.toml').write_text(_plan_toml(stare))
    m = tmp_path / 'planned.mission.toml'
    m.write_text(
        mission.read_text().replace(
            '[prediction]\nlaw = "nadir"', '[prediction]\ntimeline = "plan.toml"'
        )
    )
    return run_replay(load_replay_inputs(mcap, m))


@pytest.mark.slow
@pytest.mark.parametrize('late_s', [30.0, 0.0])
def test_a_late_slew_is_dated_on_the_flown_attitude(tmp_path, late_s):
    from replay.simulation.pass_simulation import LeoScenario
    from replay.simulation.pass_writer import write_scenario

    base = LeoScenario(duration_s=1800.0, planted=(), seed=4)
    flown, stare = _three_legs(base.orbit(), base.t0_ns, late_s)
    import dataclasses

    sc = dataclasses.replace(base, flown=flown)
    mcap, mission, _ = write_scenario(sc, tmp_path / 'flown.mcap')
    res = _replay_against_the_plan(tmp_path, mcap, mission, stare)
    doc = summary(res)
    slews = {leg['name']: leg for leg in doc['timeline'] if leg['kind'] == 'slew'}
    into_stare, back = slews['slew nadir → stare'], slews['slew stare → nadir back']
    print(
        f'\nplanted {late_s} s: dated {into_stare["delay_s"]} s and {back["delay_s"]} s; settling {[leg.get("settling_s") for leg in doc["timeline"]]}'
    )
    assert abs(into_stare['delay_s']) <= 1.0
    assert abs(back['delay_s'] - late_s) <= 1.0
    late = [e for e in res.events if e.kind == 'late_transition']
    if late_s:
        assert (
            len(late) == 1 and 'stare → nadir back' in late[0].message and 'late' in late[0].message
        )
        assert abs((late[0].start_ns - (base.t0_ns + 1200 * S)) * 1e-9 - late_s) <= 1.0
    else:
        assert late == [] and not [e for e in res.events if e.kind == 'transition_missed']
    # the simulator's /aocs/mode channel (UInt8 codes, 1 Hz) against the plan's leg modes
    modes = [e for e in res.events if e.kind.startswith('mode_')]
    if late_s:
        assert [e.kind for e in modes] == ['mode_late']
        assert abs(modes[0].values['delay_s'] - late_s) <= 1.0
    else:
        assert modes == []
        assert [r['status'] for r in doc['modes']['transitions']] == ['on time', 'on time']
    # flown at its limits (0.5°/s coasting, 0.02°/s² braking): inside them, no slew_limit
    assert not [e for e in res.events if e.kind == 'slew_limit']
    from replay.analysis.timeline_comparison import slew_peaks

    for tr, slew in zip(res.predictor.transitions, (into_stare, back), strict=True):
        p = slew_peaks(res, tr, slew['delay_s'])  # the peaks within the limit and their noise
        assert 0.49 < slew['peak_rate_deg_s'] <= 0.5 * 1.01 + np.degrees(p['rate_3sigma'])
        assert slew['peak_accel_deg_s2'] <= 0.02 * 1.01 + np.degrees(p['accel_3sigma'])


@pytest.mark.slow
def test_a_slew_flown_beyond_its_limits_is_an_event(tmp_path):
    """Flown at 1°/s and 0.04°/s², planned at 0.5°/s and 0.02°/s²: both slews exceed both."""
    import dataclasses

    from replay.simulation.pass_simulation import LeoScenario
    from replay.simulation.pass_writer import write_scenario

    base = LeoScenario(duration_s=1800.0, planted=(), seed=5)
    flown, stare = _three_legs(base.orbit(), base.t0_ns, 0.0, rate_deg_s=1.0, accel_deg_s2=0.04)
    mcap, mission, _ = write_scenario(
        dataclasses.replace(base, flown=flown), tmp_path / 'fast.mcap'
    )
    res = _replay_against_the_plan(tmp_path, mcap, mission, stare)
    over = [e for e in res.events if e.kind == 'slew_limit']
    print(f'\n{[e.message for e in over]}')
    assert len(over) == 2
    from replay.analysis.timeline_comparison import AVERAGE_S, averaged_peaks, slew_peaks

    planned = res.predictor.transitions
    delays = [g['delay_s'] for g in res.legs if g['kind'] == 'slew']
    for e, tr, plan, delay in zip(over, flown.transitions, planned, delays, strict=True):
        noise = slew_peaks(res, plan, delay)  # the measurement's own 3σ
        # the flown profile's peak rate: √(φ α) for a triangle, capped at 1°/s when it coasts;
        # a 2 s average lowers a triangle's peak by α T / 4
        peak = min(np.degrees(np.sqrt(tr.angle * np.radians(0.04))), 1.0)
        tol = 0.01 * peak + np.degrees(noise['rate_3sigma'])
        low = peak - 0.04 * AVERAGE_S / 4 - tol
        assert low <= e.values['peak_rate_deg_s'] <= peak + tol, (e.values, peak)
        # the acceleration against the flown profile's own, taken the same way over the same
        # span (the step in rate where a rest-to-rest slew leaves the rotating nadir leg included)
        shift = round(delay * 1e9)  # over the span the replay looked at, the dated plan's
        k = np.flatnonzero(
            (res.fi.t_ns >= plan.start_ns + shift) & (res.fi.t_ns <= plan.end_ns + shift)
        )
        true_w = dataclasses.replace(base, flown=flown).true_attitude(res.fi.t_ns[k])[1]
        _, true_accel = averaged_peaks(true_w, 0.1, round(AVERAGE_S / 0.1))
        accel_tol = 0.01 * np.degrees(true_accel) + np.degrees(noise['accel_3sigma'])
        assert abs(e.values['peak_accel_deg_s2'] - np.degrees(true_accel)) <= accel_tol, e.values
        assert np.degrees(true_accel) >= 0.04 * 0.99  # at least the bang's
        assert 'rate' in e.message and 'acceleration' in e.message
