"""The replay's AEM names the spacecraft, says when it was written and prints no negative zero.

Read twice: by the project's AEM reader and by a line parser written here from CCSDS 504.0-B-2
(KVN: ``KEY = value`` lines, the data lines between DATA_START and DATA_STOP).
"""

from __future__ import annotations

import dataclasses
import re
from datetime import UTC, datetime

import numpy as np
from scipy.spatial.transform import Rotation

from replay.ccsds.aem import aem_from_attitude, read_aem, write_aem
from replay.outputs.replay_outputs import write_attitude_aem


def parse_kvn(text: str) -> tuple[dict[str, str], list[list[str]]]:
    """Header and metadata keys, and the data lines' fields, of a single-segment KVN AEM."""
    keys, rows, in_data = {}, [], False
    for line in text.splitlines():
        line = line.strip()
        if line in ('DATA_START', 'DATA_STOP'):
            in_data = line == 'DATA_START'
        elif in_data and line and not line.startswith('COMMENT'):
            rows.append(line.split())
        elif '=' in line and not line.startswith('COMMENT'):
            key, value = (s.strip() for s in line.split('=', 1))
            keys[key] = value
    return keys, rows


def _with_object(res, **mission_keys):
    mission = res.inputs.mission
    raw = {**mission.raw, 'mission': {**mission.raw.get('mission', {}), **mission_keys}}
    inputs = dataclasses.replace(res.inputs, mission=dataclasses.replace(mission, raw=raw))
    return dataclasses.replace(res, inputs=inputs)


def test_replay_aem_names_the_mission_object_and_its_creation(planted, tmp_path):
    res = _with_object(planted[0], object_name='MARMOTTE-LEO-1', object_id='2026-123B')
    path = write_attitude_aem(res, tmp_path / 'attitude.aem')
    text = path.read_text()
    keys, rows = parse_kvn(text)
    assert keys['OBJECT_NAME'] == 'MARMOTTE-LEO-1' and keys['OBJECT_ID'] == '2026-123B'
    written = datetime.fromisoformat(keys['CREATION_DATE']).replace(tzinfo=UTC)
    assert abs((datetime.now(UTC) - written).total_seconds()) < 60
    assert not re.search(r'(?<![\w.])-0\.0(?![0-9])', text)
    assert len(rows) > 100 and all(len(r) == 8 for r in rows)  # epoch, q (4), ω (3)
    seg = read_aem(path).segments[0]
    assert seg.metadata['OBJECT_ID'] == '2026-123B'
    assert seg.values.shape == (len(rows), 7)


def test_default_object_is_the_mission_name_and_unknown(planted, tmp_path):
    keys, _ = parse_kvn(write_attitude_aem(planted[0], tmp_path / 'a.aem').read_text())
    assert keys['OBJECT_NAME'] == planted[0].inputs.mission.name.upper()
    assert keys['OBJECT_ID'] == 'UNKNOWN'


def test_negative_zeros_are_written_as_zero(tmp_path):
    # an attitude about z only: the x and y quaternion components are ±0 exactly
    t = np.arange(5, dtype=np.int64) * 10**9
    rot = Rotation.from_rotvec(np.outer(-np.linspace(0.1, 0.5, 5), [0, 0, 1]))
    omega = np.tile([-0.0, 0.0, -1e-3], (5, 1))
    aem = aem_from_attitude(t, rot, omega_spacecraft=omega)
    text = write_aem(aem, tmp_path / 'z.aem').read_text()
    _, rows = parse_kvn(text)
    assert not any(field.startswith('-0.0') and float(field) == 0 for r in rows for field in r[1:])
    assert read_aem(tmp_path / 'z.aem').segments[0].values.shape == (5, 7)
