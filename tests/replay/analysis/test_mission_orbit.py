"""The mission's orbit: an OEM a little shorter than the pass is extrapolated, not refused;
one far too short is refused naming the file, the key and the first uncovered epoch."""

import re

import numpy as np
import pytest

from ingest.errors import MissionConfigError
from replay.analysis.pass_replay import load_replay_inputs, run_replay
from replay.simulation.pass_simulation import LeoScenario
from replay.simulation.pass_writer import write_pass


def _oem(path, t_ns, r, v) -> None:
    lines = [
        'CCSDS_OEM_VERS = 2.0', 'CREATION_DATE = 2026-01-01T00:00:00', 'ORIGINATOR = TEST',
        'META_START', 'OBJECT_NAME = LEO', 'OBJECT_ID = 2026-001A', 'CENTER_NAME = EARTH',
        'REF_FRAME = GCRF', 'TIME_SYSTEM = UTC',
        f'START_TIME = {np.datetime64(int(t_ns[0]), "ns")}',
        f'STOP_TIME = {np.datetime64(int(t_ns[-1]), "ns")}', 'META_STOP',
    ]  # fmt: skip
    for t, p, w in zip(t_ns, r / 1e3, v / 1e3, strict=True):
        lines.append(f'{np.datetime64(int(t), "ns")} ' + ' '.join(f'{x:.9f}' for x in (*p, *w)))
    path.write_text('\n'.join(lines) + '\n')


@pytest.fixture(scope='module')
def leo(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('oem')
    log, mission, _ = write_pass('leo', tmp / 'p.mcap', duration_s=300.0, planted=())
    return tmp, log, mission


def _with_oem(tmp, mission, shortfall_s: float, name: str):
    sc = LeoScenario(duration_s=300.0)
    end = sc.t0_ns + 300_000_000_000 - round(shortfall_s * 1e9)
    t = np.arange(sc.t0_ns, end + 1, 10_000_000_000, dtype=np.int64)
    t[-1] = end
    r, v = sc.orbit().state_gcrf(t)
    _oem(tmp / f'{name}.oem', t, r, v)
    text = re.sub(
        r'\[orbit\.elements\][^\[]*', f'[orbit]\noem = "{name}.oem"\n\n', mission.read_text()
    )
    path = tmp / f'{name}.toml'
    path.write_text(text)
    return path


def test_an_oem_a_second_short_is_extrapolated(leo):
    tmp, log, mission = leo
    res = run_replay(load_replay_inputs(log, _with_oem(tmp, mission, 0.9, 'short')))
    truth = res.comparisons['truth']
    assert np.degrees(np.sqrt(np.mean(np.sum(truth.error**2, axis=1)))) < 0.02


def test_an_oem_minutes_short_names_the_key_and_the_epoch(leo):
    tmp, log, mission = leo
    with pytest.raises(
        MissionConfigError, match=r'far\.toml: \[orbit\] oem: .*first uncovered epoch 20'
    ):
        load_replay_inputs(log, _with_oem(tmp, mission, 120.0, 'far'))
