"""The kernels compiled ahead in child processes: the gate's waits, and signatures that match.

The slow test is the one that matters: with an empty numba cache, the children's kernels must
be the ones the replay then calls (its signatures, its callees), or the command would compile
them a second time after waiting for the children.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from replay import compile_ahead
from replay.compile_ahead import KERNEL_GROUPS, KERNEL_LANES, CompileAhead
from replay.simulation.pass_writer import write_pass


def _script(text: str) -> list[str]:
    return [sys.executable, '-c', textwrap.dedent(text)]


def _children(*scripts: str) -> CompileAhead:
    assert len(scripts) == len(KERNEL_LANES)
    return CompileAhead([_script(s) for s in scripts])


def test_a_step_waits_for_its_lane_and_other_steps_do_not():
    # lane 0 says it is ready at once; lane 1 would take 1000 s and says nothing
    ahead = _children("print('ready filter', flush=True)", 'import time; time.sleep(1000)')
    try:
        seen: list[str] = []
        gate = ahead.gate(seen.append)
        gate('read the pass')  # no kernels: no wait on the silent lane
        gate('filter')
        assert seen == ['read the pass', 'filter']  # the bar told before the wait
        assert 'filter' in ahead._done and 'smoother' not in ahead._done
    finally:
        ahead.close()
    assert all(c.poll() is not None for c in ahead._children)  # the sleeping child stopped


def test_a_child_that_dies_releases_its_steps():
    # lane 1 exits with nothing said (a crash): its steps are the command's to compile
    ahead = _children("print('ready filter', flush=True)", 'raise SystemExit(3)')
    try:
        for g in KERNEL_LANES[1]:
            ahead.wait(g.step)  # returns: the lane's child is gone
    finally:
        ahead.close()


def test_a_failed_group_releases_its_step():
    ahead = _children(
        "print('failed filter', flush=True); import time; time.sleep(1000)",
        "print('ready smoother', flush=True)",
    )
    try:
        ahead.wait('filter')
        ahead.wait('smoother')
    finally:
        ahead.close()


def test_a_warm_cache_starts_no_child(monkeypatch):
    monkeypatch.setattr(compile_ahead, 'filter_kernels_cached', lambda: True)
    with compile_ahead.begin() as ahead:
        progress = print
        assert ahead.gate(progress) is progress
        assert not hasattr(ahead, '_children')


def test_a_lane_that_is_not_one(capsys):
    assert compile_ahead.main(['7']) == 2
    assert 'expected a lane 0-1, got' in capsys.readouterr().err


def test_the_gated_steps_are_the_ones_the_replay_announces(tmp_path):
    from replay.analysis.pass_replay import load_replay_inputs, run_replay

    path, mission, _ = write_pass('leo', tmp_path / 'leo.mcap', planted=(), duration_s=120.0)
    steps: list[str] = []
    run_replay(load_replay_inputs(path, mission), progress=steps.append)
    gated = {g.step for g in KERNEL_GROUPS} - {'filter updates'}
    assert gated <= set(steps), gated - set(steps)
    assert 'filter updates' not in steps  # the one group no step waits for
    assert (
        steps.index('filter') < steps.index('smoother') < steps.index('prediction and comparisons')
    )  # the order the lanes compile them in


# what the replay then compiled, in a process of its own on the children's cache
_REPLAY_MISSES = """
import json, sys
from replay.compile_ahead import KERNEL_GROUPS, filter_kernels_cached
assert filter_kernels_cached()
from replay.analysis.pass_replay import load_replay_inputs, run_replay
run_replay(load_replay_inputs(sys.argv[1], sys.argv[2]))
import importlib
report = {}
for g in KERNEL_GROUPS:
    for module, name, _ in g.kernels:
        stats = getattr(importlib.import_module(module), name).stats
        report[name] = [sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]
print(json.dumps(report))
"""

# the first lane's filter tree compiled after the second lane: what did it compile itself?
_LANE_ZERO_COMPILES = """
import json
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data['dispatcher'].py_func.__name__)
    def on_end(self, ev):
        pass
event.register('numba:compile', Listener())
from replay.compile_ahead import KERNEL_LANES
for g in KERNEL_LANES[0]:
    g.compile()
print(json.dumps(compiled))
"""


@pytest.mark.slow
def test_the_children_compile_what_the_replay_calls(tmp_path):
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path / 'numba')}

    def python(*args: str) -> str:
        done = subprocess.run(
            [sys.executable, *args], capture_output=True, text=True, env=env, check=False
        )
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout

    said = python('-m', 'replay.compile_ahead', '1').split('\n')
    assert said[:-1] == [f'ready {g.step}' for g in KERNEL_LANES[1]], said
    # the first lane finds the second's kernels (the segment's callees) in the cache
    compiled = json.loads(python('-c', _LANE_ZERO_COMPILES))
    assert 'mekf_segment' in compiled and '_transition' in compiled
    lane_one = {name for g in KERNEL_LANES[1] for _, name, _ in g.kernels}
    assert not lane_one & set(compiled), lane_one & set(compiled)

    path, mission, _ = write_pass('leo', tmp_path / 'leo.mcap', planted=(), duration_s=120.0)
    report = json.loads(python('-c', _REPLAY_MISSES, str(path), str(mission)))
    missed = {name: hm for name, hm in report.items() if hm[1]}
    assert not missed, f'compiled again by the replay (hits, misses): {missed}'
    assert report['mekf_segment'][0] >= 1 and report['rts_loop'][0] >= 1  # loaded, and used


def test_the_children_import_the_files_this_process_imported(tmp_path, monkeypatch):
    """A copy of the package in the working directory (a checkout) is not the one compiled."""
    decoy = tmp_path / 'replay'
    decoy.mkdir()
    (decoy / '__init__.py').write_text('')
    marker = tmp_path / 'decoy-ran'
    (decoy / 'compile_ahead.py').write_text(f'open({str(marker)!r}, "w").close()\n')
    monkeypatch.chdir(tmp_path)
    ahead = CompileAhead()
    try:
        for g in KERNEL_GROUPS:
            ahead.wait(g.step)  # the kernels are in this checkout's cache: loaded, not compiled
        assert {g.step for g in KERNEL_GROUPS} <= ahead._done
    finally:
        ahead.close()
    assert not marker.exists()
