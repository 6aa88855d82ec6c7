"""``marmotte reconstruct --filter ekf|ukf [--smooth]`` on a simulated pass, read back from disk.

The written files are read with pyarrow and the mcap library's own ROS 2 decoder, and the
attitude compared with the simulator's truth channel.
"""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from replay.analysis.attitude_comparison import attitude_error
from replay.analysis.pass_replay import load_replay_inputs
from replay.cli import main
from replay.simulation.pass_writer import write_pass

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def leo(tmp_path_factory):
    d = tmp_path_factory.mktemp('filtered')
    path, mission, _ = write_pass('leo', d / 'p.mcap', duration_s=300.0, planted=())
    return d, path, mission


def _against_truth(path, mission, table):
    inputs = load_replay_inputs(path, mission)
    t_q, q = inputs.values('truth')
    t = table['t_ns'].to_numpy()
    k = np.searchsorted(t_q, t)
    assert np.array_equal(t_q[k], t)
    est = np.column_stack([table[f'q_{a}'].to_numpy() for a in 'xyzw'])
    err = attitude_error(q[k, :4], est)
    s3 = np.column_stack([table[f'attitude_3sigma_{a}_rad'].to_numpy() for a in 'xyz'])
    return err, s3


@pytest.mark.parametrize(('method', 'smooth'), [('ekf', True), ('ekf', False), ('ukf', False)])
def test_filtered_attitude_on_disk_follows_the_truth(leo, method, smooth, capsys):
    d, path, mission = leo
    out = d / f'{method}{"_smooth" if smooth else ""}'
    args = ['reconstruct', str(path), '--config', str(mission), '-o', str(out), '--filter', method]
    assert main([*args, '--smooth'] if smooth else args) == 0
    table = pq.read_table(out / 'attitude.parquet')
    err, s3 = _against_truth(path, mission, table)
    inside = np.mean(np.all(np.abs(err) <= s3, axis=1))
    rms = np.degrees(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    with capsys.disabled():
        print(
            f'\n{method}{" + RTS" if smooth else ""}: RMS {rms:.4f} deg, {100 * inside:.2f} % inside 3σ on every axis'
        )
    assert rms < 0.01
    assert inside > 0.97  # the first seconds converge from the initial attitude
    # the CSV carries the same numbers, the MCAP the same quaternions
    csv = np.loadtxt(out / 'attitude.csv', delimiter=',', skiprows=1, dtype=np.float64)
    np.testing.assert_allclose(
        csv[:, 1:5],
        np.column_stack([table[f'q_{a}'].to_numpy() for a in 'xyzw']),
        rtol=0,
        atol=1e-16,
    )
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(out / 'attitude.mcap', 'rb') as f:
        msgs = [
            m
            for _, _, _, m in make_reader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages(topics=['/attitude/estimate'])
        ]
    assert len(msgs) == len(table)
    assert msgs[7].body_from_gcrf.w == table['q_w'].to_numpy()[7]
    assert msgs[7].attitude_3sigma.x == table['attitude_3sigma_x_rad'].to_numpy()[7]


def test_smoothing_needs_the_ekf(leo, capsys):
    d, path, mission = leo
    base = ['reconstruct', str(path), '--config', str(mission), '-o', str(d / 'x')]
    assert main([*base, '--smooth']) == 2
    assert main([*base, '--filter', 'ukf', '--smooth']) == 2
    assert 'needs --filter ekf' in capsys.readouterr().err
    assert not (d / 'x').exists()


def test_calibration_columns_are_named_for_the_gyro_model():
    from replay.analysis.filtered_reconstruction import AttitudeEstimate, _columns

    n = 4
    p = np.tile(np.eye(15) * 1e-6, (n, 1, 1))
    cal = np.tile(np.arange(9.0) * 1e-4, (n, 1))
    est = AttitudeEstimate(
        np.arange(n, dtype=np.int64), np.tile([0, 0, 0, 1.0], (n, 1)), np.zeros((n, 3)), p,
        'ekf', True, cal,
    )  # fmt: skip
    cols = _columns(est)
    assert np.all(cols['scale_factor_z'] == 2e-4)
    assert np.all(cols['misalignment_zy_rad'] == 8e-4)
    assert np.allclose(cols['misalignment_xy_3sigma_rad'], 3e-3)
    assert np.allclose(cols['scale_factor_x_3sigma'], 3e-3)
