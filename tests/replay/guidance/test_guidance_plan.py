"""Guidance plan files: reading, validation errors that name the field, JSON round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from replay.guidance.impulse_planning import rdv_dir
from replay.guidance.plan_files import PlanError, plan_from_dict, read_plan, write_plan_json

ATV_TOML = """
[target]
epoch = "2026-03-01T00:00:00"
semi_major_axis_m = 6763e3
eccentricity = 0.0052
true_anomaly_deg = 0.0
mu_m3_s2 = 3.986e14

[start]
offset_s = 7
state_lvlh = [-30e3, 0, 5e3, 8.51, 0, 0]

[end]
epoch = "2026-03-01T00:45:07"
state_lvlh = [-3.5e3, 0, -100, 0, 0, 0]
box_lvlh = [40, 40, 40, 0.04, 0.04, 0.04]

[planner]
method = "rdv_dir"
impulses = 100

[[impulse]]
offset_s = 716
dv = [0.0, 0.0, -1.95]
frame = "rsw"
"""


def _write(tmp_path, text, name='plan.toml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_dates_states_and_frames(tmp_path):
    plan = read_plan(_write(tmp_path, ATV_TOML))
    assert plan.t1_s == 7.0
    assert plan.tf_s == pytest.approx(2707.0)  # from its epoch
    assert plan.orbit.a_m == 6763e3 and plan.orbit.e == 0.0052
    assert plan.x1_lvlh[3] == 8.51
    # an RSW Δv (−1.95 m/s along the orbit normal... here radial z_rsw) mapped to LVLH
    # z_rsw = normal → y_lvlh = −z_rsw
    assert np.allclose(plan.impulses.dv_lvlh[0], [0.0, 1.95, 0.0])


@pytest.mark.parametrize(
    ('edit', 'message'),
    [
        (
            ('state_lvlh = [-30e3, 0, 5e3, 8.51, 0, 0]', 'state_lvlh = [-30e3, 0, 5e3, 8.51]'),
            r'\[start\]\.state_lvlh: expected 6 numbers',
        ),
        (
            ('eccentricity = 0.0052', 'eccentricity = 1.2'),
            r'\[target\]: expected semi_major_axis_m > 0 and 0 ≤ eccentricity < 1',
        ),
        (
            ('method = "rdv_dir"', 'method = "lambert"'),
            r'\[planner\]\.method: expected one of rdv_dir, rdv_ind2, two_impulse',
        ),
        (('impulses = 100', 'impulses = 1'), r'\[planner\]\.impulses: expected at least 2'),
        (('frame = "rsw"', 'frame = "eci"'), r'\[\[impulse\]\] #1\.frame: expected lvlh or rsw'),
        (
            ('[start]\noffset_s = 7\n', '[start]\noffset_s = 7\nepoch = "2026-03-01T00:00:07"\n'),
            r'\[start\]: give offset_s or epoch, not both',
        ),
        (
            ('epoch = "2026-03-01T00:45:07"', 'epoch = "2026-02-28T00:00:00"'),
            r'\[end\]: expected a date after \[start\]',
        ),
        (('impulses = 100', 'impulses = 100\nsolver = "x"'), r'\[planner\]\.solver: unknown field'),
        (('semi_major_axis_m = 6763e3\n', ''), r'\[target\]\.semi_major_axis_m: missing'),
        (('mu_m3_s2 = 3.986e14', 'mu_m3_s2 = "big"'), r'\[target\]\.mu_m3_s2: expected'),
    ],
)
def test_errors_name_the_file_and_the_field(tmp_path, edit, message):
    path = _write(tmp_path, ATV_TOML.replace(*edit))
    with pytest.raises(PlanError, match=message) as info:
        read_plan(path)
    assert str(path) in str(info.value)


def test_invalid_toml_and_json_name_the_file(tmp_path):
    with pytest.raises(PlanError, match='invalid TOML'):
        read_plan(_write(tmp_path, '[target\nx = 1'))
    with pytest.raises(PlanError, match=r'line 2: invalid JSON'):
        read_plan(_write(tmp_path, '{\n"target": ,}', 'p.json'))


def test_json_round_trip_is_exact(tmp_path):
    plan = read_plan(_write(tmp_path, ATV_TOML))
    plan = plan.with_impulses(rdv_dir(plan.problem(), 20).significant())
    out = write_plan_json(plan, tmp_path / 'out.json')
    again = read_plan(out)
    assert again.as_dict() == json.loads(out.read_text())
    assert np.array_equal(again.impulses.dv_lvlh, plan.impulses.dv_lvlh)
    assert np.array_equal(again.impulses.t_s, plan.impulses.t_s)
    assert again.box_lvlh.tolist() == plan.box_lvlh.tolist()


def test_plan_from_dict_unknown_table():
    with pytest.raises(PlanError, match='orbit: unknown table'):
        plan_from_dict({'orbit': {}}, 'x.toml')
