"""The main job on the simulated Hipparcos scanner: Bois's torques, gas jets, a misfired jet.

The truth is Euler's equations integrated between jets; the prediction is Bois's analytic
theory from the mission file. The checks on the truth itself are independent of both: its
body rate against the derivative of its own quaternions, its 1-2-3 angles against explicit
elementary rotation matrices, and the ±10′ band it must keep about the prediction.
"""

from __future__ import annotations

import numpy as np
import pytest

from replay.analysis.mission_tables import prediction_provider
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.hipparcos_scenario import ARCSEC, HipparcosScenario
from replay.simulation.pass_simulation import sample_grid
from replay.simulation.pass_writer import write_pass
from sensors.quaternions import compose_xyzw, rotvec_from_xyzw
from tests.replay.analysis.scenario_checks import (
    assert_inside_3sigma,
    assert_planted_events_within_one_second,
)

pytestmark = pytest.mark.slow

CONJ = np.array([-1.0, -1.0, -1.0, 1.0])


def _passive(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    m = np.eye(3)
    i, j = [k for k in range(3) if k != axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, s, -s, c
    return m if axis != 1 else m.T  # R2 keeps Bois's sign: [[c, 0, −s], [0, 1, 0], [s, 0, c]]


@pytest.fixture(scope='module')
def clean_truth():
    sc = HipparcosScenario(planted=())
    t = sample_grid(sc.t0_ns, sc.duration_s, 10.0)
    angles, pqr = sc.true_angles(t)
    q, w = sc.true_attitude(t)
    return sc, t, angles, pqr, q, w


def test_truth_body_rate_is_the_derivative_of_its_attitude_between_jets(clean_truth):
    sc, t, _, _, q, w = clean_truth
    rel = rotvec_from_xyzw(compose_xyzw(q[1:], q[:-1] * CONJ))
    w_fd = -rel / 0.1
    mid = 0.5 * (w[1:] + w[:-1])
    jets = sc.jet_epochs_ns()
    clear = np.all((t[:-1, None] >= jets[None]) | (t[1:, None] < jets[None]), axis=1)
    err = np.abs(w_fd - mid)[clear].max()
    assert err < 1e-9 * np.abs(w).max() + 1e-12  # second order in Δt: ~1e-13 rad/s here


def test_truth_angles_are_bois_passive_1_2_3(clean_truth):
    sc, _, angles, _, q, _ = clean_truth
    from scipy.spatial.transform import Rotation

    oxyz_from_gcrf = sc.gcrf_from_oxyz().inv().as_matrix()
    for k in (0, 1234, 40_000):
        a, b, g = angles[k]
        body_from_oxyz = _passive(2, g) @ _passive(1, b) @ _passive(0, a)
        np.testing.assert_allclose(
            Rotation.from_quat(q[k]).as_matrix(), body_from_oxyz @ oxyz_from_gcrf, atol=1e-12
        )


def test_spin_axis_starts_43_degrees_from_the_sun(clean_truth):
    from scipy.spatial.transform import Rotation

    from sensors.ephemerides import sun_position_gcrf

    _, t, _, _, q, _ = clean_truth
    z = Rotation.from_quat(q[:1]).inv().apply([0.0, 0.0, 1.0])[0]
    sun = sun_position_gcrf(t[:1])[0]
    assert np.degrees(np.arccos(z @ sun / np.linalg.norm(sun))) == pytest.approx(43.0, abs=1e-6)


def test_jets_keep_the_truth_within_ten_arcminutes_of_the_prediction(clean_truth):
    sc, t, angles, _, _, _ = clean_truth
    predicted, _ = sc.theory().angles(t)
    d = angles - predicted
    d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
    worst = np.abs(d).max(axis=0) / ARCSEC / 60
    print(
        f'\ntruth − Bois order 2, max over the pass: α {worst[0]:.2f}′ β {worst[1]:.2f}′ γ {worst[2]:.2f}′'
    )
    assert worst.max() < 10.0
    assert worst.max() > 0.5  # the model is 2 % off and the jets are not perfect: it moves


@pytest.fixture(scope='module')
def planted(tmp_path_factory):
    d = tmp_path_factory.mktemp('hipparcos')
    path, mission, truth = write_pass(
        'hipparcos', d / 'hp.mcap', planted=HipparcosScenario.anomalies
    )
    return run_replay(load_replay_inputs(path, mission)), truth


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    d = tmp_path_factory.mktemp('hipparcos_clean')
    path, mission, _ = write_pass('hipparcos', d / 'hp.mcap', planted=())
    return run_replay(load_replay_inputs(path, mission))


def test_the_mission_file_prediction_is_the_scenario_theory(clean):
    name, provider = prediction_provider(clean.inputs.mission, clean.inputs.orbit)
    assert name == 'bois'
    t = clean.fi.t_ns[::1000]
    ours = provider.attitude(t).body_from_gcrf_xyzw
    theirs = HipparcosScenario().theory().attitude(t).body_from_gcrf_xyzw
    assert np.all(np.abs(np.einsum('ij,ij->i', ours, theirs)) > 1 - 1e-15)


def test_every_planted_anomaly_is_an_event_within_one_second(planted, capsys):
    res, truth = planted
    where = {
        'misexecuted_jet': ('rate_step', truth.anomalies['misexecuted_jet']['t_ns']),
        'bias_step': ('bias_step', truth.anomalies['bias_step']['t_ns']),
        'star_tracker_dropout': ('sensor_dropout', truth.anomalies['star_tracker_dropout']['start_ns']),
    }  # fmt: skip
    assert_planted_events_within_one_second(res, where, capsys)
    jet = min((e for e in res.events if e.kind == 'rate_step'), key=lambda e: e.start_ns)
    # 20″/s about α, seen in body axes: its size, not only its date
    assert np.degrees(np.linalg.norm(jet.values['step_rad_s'])) * 3600 == pytest.approx(
        20.0, abs=3.0
    )
    assert any(e.kind == 'pointing_error' and e.start_ns > jet.start_ns for e in res.events)


def test_clean_scan_reports_no_event(clean):
    assert clean.events == []


@pytest.mark.parametrize('which', ['planted', 'clean'])
def test_error_against_truth_inside_the_smoother_3sigma(which, planted, clean, capsys):
    res = planted[0] if which == 'planted' else clean
    assert_inside_3sigma(res, f'hipparcos {which}', capsys)
