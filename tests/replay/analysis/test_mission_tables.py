"""Mission-file tables the replay reads: each mistake names the file, the key and what was expected."""

from __future__ import annotations

import pytest

from ingest.errors import MissionConfigError
from replay.analysis.mission_tables import prediction_provider
from replay.analysis.pass_replay import load_replay_inputs
from replay.simulation.pass_writer import write_pass


@pytest.fixture(scope='module')
def leo(tmp_path_factory):
    d = tmp_path_factory.mktemp('mission')
    path, mission, _ = write_pass('leo', d / 'p.mcap', duration_s=120.0, planted=())
    return path, mission.read_text()


def _load_and_predict(path, mission):
    inputs = load_replay_inputs(path, mission)
    return prediction_provider(inputs.mission, inputs.orbit)


@pytest.mark.parametrize(
    ('old', 'new', 'key'),
    [
        ('target = "nadir"', 'target = "nadir"\nsigmaa = 1.0', '[filter.sensors.earth] sigmaa'),
        ('kind = "dihedral_pair"', 'kind = "dihedral"', '[filter.sensors.earth] kind'),
        (
            'sensitive_axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]',
            'sensitive_axes = [[1.0, 0.0, 0.0]]',
            '[filter.sensors.earth] sensitive_axes',
        ),
        (
            'sensitive_axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]',
            'sensitive_axes = [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]',
            '[filter.sensors.earth] sensitive_axes',
        ),
        (
            'law = "nadir"',
            'law = "bois"\nepoch = "2026-06-21T06:00:00Z"',
            '[prediction] inertia_kg_m2',
        ),
        ('law = "nadir"', 'law = "bois"\ninertia = 3', '[prediction] inertia'),
        ('law = "nadir"', 'law = "sideways"', '[prediction] law'),
        ('roll_sigma = 0.00024', 'roll_sigma = -1.0', '[filter.sensors.star_tracker] roll_sigma'),
        (
            'target = "nadir"',
            'target = "nadir"\nroll_sigma = 1e-4',
            '[filter.sensors.earth] roll_sigma',
        ),
        ('[filter]', '[filter]\nreinit_after = 60', '[filter] reinit_after'),
        ('[filter]', '[filter]\nscale_factor = 1', '[filter] scale_factor'),
    ],
)
def test_a_broken_table_is_refused_with_its_key(leo, tmp_path, old, new, key):
    path, text = leo
    assert old in text
    mission = tmp_path / 'broken.mission.toml'
    mission.write_text(text.replace(old, new, 1))
    with pytest.raises(MissionConfigError) as err:
        _load_and_predict(path, mission)
    assert err.value.key == key
    assert 'broken.mission.toml' in str(err.value) and 'expected' in str(err.value)


def test_star_tracker_covariance_is_wider_about_its_boresight(leo):
    import numpy as np

    path, _ = leo
    inputs = load_replay_inputs(path, path.parent / 'p.mission.toml')
    star = next(s for s in inputs.sensors if s.kind == 'quaternion')
    cov = star.quaternion_covariance()
    bore = np.asarray(star.boresight) / np.linalg.norm(star.boresight)
    assert bore @ cov @ bore == pytest.approx(star.roll_sigma**2, rel=1e-12)
    across = np.cross(bore, [0.0, 1.0, 0.0])
    across /= np.linalg.norm(across)
    assert across @ cov @ across == pytest.approx(star.sigma**2, rel=1e-12)
    assert star.roll_sigma == pytest.approx(8 * star.sigma)


def test_plan_table_names_a_stream_and_a_plan(leo, tmp_path):
    path, text = leo
    mission = tmp_path / 'plan.mission.toml'
    mission.write_text(text + '\n[plan]\nfile = "none.json"\nnavigation = "relnav"\n')
    with pytest.raises(MissionConfigError) as err:
        load_replay_inputs(path, mission)
    assert err.value.key == '[plan] file'  # no such file: said before anything is read
    (tmp_path / 'none.json').write_text('{}')
    with pytest.raises(MissionConfigError) as err:
        load_replay_inputs(path, mission)
    assert err.value.key == '[plan] navigation'


def test_lockout_zero_switches_the_test_off(tmp_path):
    from ingest.mission import load_mission
    from replay.analysis.mission_tables import sensor_specs

    path = tmp_path / 'm.toml'
    base = '[streams.gyro]\ntopic = "/imu"\nfield = "w"\n[filter]\ngyro = "gyro"\n'
    path.write_text(base + 'lockout_s = 0\n')
    assert sensor_specs(load_mission(path))[2].lockout_s is None
    path.write_text(base + 'lockout_s = 45.0\n')
    assert sensor_specs(load_mission(path))[2].lockout_s == 45.0
    path.write_text(base)
    assert sensor_specs(load_mission(path))[2].lockout_s == 30.0
