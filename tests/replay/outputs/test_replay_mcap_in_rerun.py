"""``replay.mcap`` opened by Rerun, a viewer we did not write: its MCAP importer turns the
Foxglove schemas into its own archetypes (``rerun mcap convert``), and we read them back.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

chunk = pytest.importorskip('rerun.chunk')


def _rerun() -> list[str]:
    exe = Path(sys.executable).with_name('rerun')
    return [str(exe)] if exe.exists() else [shutil.which('rerun') or 'rerun']


@pytest.fixture(scope='module')
def columns(planted, tmp_path_factory):
    rrd = tmp_path_factory.mktemp('rerun') / 'replay.rrd'
    done = subprocess.run(
        [*_rerun(), 'mcap', 'convert', str(planted[2]['mcap']), '-o', str(rrd)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    out: dict[str, dict[str, list]] = {}
    for c in chunk.RrdReader(rrd).store().stream():
        if c.is_static:
            continue
        rb = c.to_record_batch()
        entity = out.setdefault(str(c.entity_path), {})
        for name in rb.schema.names:
            entity.setdefault(name, []).extend(rb.column(name).to_pylist())
    return out


def test_rerun_reads_our_frames_as_transforms(planted, columns):
    res = planted[0]
    tf = columns['/tf']
    child = [f[0] for f in tf['Transform3D:child_frame']]
    parent = {f[0] for f in tf['Transform3D:parent_frame']}
    assert parent == {'gcrf'}
    assert child.count('body') == res.fi.t_ns.size
    assert child.count('body_predicted') == res.fi.t_ns.size
    q = np.array(
        [v[0] for v, c in zip(tf['Transform3D:quaternion'], child, strict=True) if c == 'body']
    )
    # Rerun keeps them as float32; ours are gcrf_from_body = conj(body_from_gcrf)
    np.testing.assert_allclose(q, res.smoothed.q * [-1, -1, -1, 1], atol=1e-6)


def test_rerun_reads_poses_logs_and_our_own_messages(planted, columns):
    res = planted[0]
    poses = columns['/attitude/reconstructed']
    assert len(poses['InstancePoses3D:quaternions']) == res.fi.t_ns.size
    assert len(columns['/events']['TextLog:text']) == len(res.events)
    texts = [t[0] for t in columns['/events']['TextLog:text']]
    assert any('bias step' in t for t in texts)
    for topic in ('/gyro_bias', '/residuals/mag', '/attitude/error/truth'):
        assert topic in columns, topic
