"""``marmotte archive``: every pass of a directory replayed on Dask, and a catalog to trend.

Each pass (an MCAP, a ROS 1 bag, a ROS 2 bag directory) is replayed with the one mission
file into ``CATALOG/passes/<name>/`` (the outputs of ``marmotte replay``). A pass whose inputs
have not changed is not replayed again: ``inputs.sha256`` beside its outputs holds the
SHA-256 of the pass's bytes, the mission file's and marmotte's version, and a match means its
``summary.json`` stands. One pass that fails (damaged beyond salvage, a mission that does not
fit it) is reported with its error and the others complete; its ``failure.json`` keeps the
error and the digest, so an unchanged bad pass is reported again without being retried.

The catalog, rewritten atomically after each run:

- ``passes.parquet``: one row per pass (status, error, warnings, span, gyro bias at start
  and end, per-sensor residual RMS and gating counts, error statistics against each
  comparison, event counts);
- ``events.parquet``: every event of every pass, with the pass's name;
- ``catalog.sqlite``: the same two tables in SQLite, with indexes on pass and time, for
  queries across the mission.

The work runs on a Dask ``LocalCluster`` (``workers`` processes, one thread each: the filter
is compiled code that holds the GIL) or on an existing scheduler. Local workers are forked from
a server that imported the replay once (where the platform has ``forkserver``), and the passes
go largest first.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from ingest.atomic import atomic_output
from ingest.errors import IngestError

STATUSES = ('replayed', 'skipped', 'failed')


def find_passes(root: Path) -> list[Path]:
    """The passes in ``root``: ``*.mcap`` and ``*.bag`` files, ROS 2 bag directories; sorted."""
    out = []
    for p in sorted(root.iterdir()):
        if (p.is_file() and p.suffix in ('.mcap', '.bag')) or (
            p.is_dir() and ((p / 'metadata.yaml').exists() or any(p.glob('*.db3')))
        ):
            out.append(p)
    return out


def input_digest(pass_path: Path, mission: Path) -> str:
    """SHA-256 of marmotte's version, the mission file and the pass (every file of a bag)."""
    h = hashlib.sha256()
    h.update(f'marmotte {metadata.version("marmotte")}\n'.encode())
    files = (
        sorted(f for f in pass_path.rglob('*') if f.is_file())
        if pass_path.is_dir()
        else [pass_path]
    )
    for f in [mission, *files]:
        h.update(f'{f.name}\n'.encode())
        with open(f, 'rb') as handle:
            while chunk := handle.read(1 << 20):
                h.update(chunk)
    return h.hexdigest()


def pass_row(doc: dict[str, Any]) -> dict[str, Any]:
    """The catalog's row of one ``summary.json``: flat columns, SI and degrees as named."""
    p = doc['pass']
    row: dict[str, Any] = {
        'start_ns': p['start_ns'],
        'end_ns': p['end_ns'],
        'duration_s': p['duration_s'],
        'filter_steps': p['filter_steps'],
        'warnings': json.dumps(p['warnings']),
    }
    bias = doc['gyro_bias']
    for i, axis in enumerate('xyz'):
        row[f'bias_initial_{axis}_rad_s'] = bias['initial_rad_s'][i]
        row[f'bias_final_{axis}_rad_s'] = bias['final_rad_s'][i]
    row['bias_steps'] = len(bias['steps'])
    for name, s in doc['sensors'].items():
        row[f'count_{name}'] = s['count']
        if 'accepted' in s:
            row[f'residual_rms_deg_{name}'] = s['residual_rms_deg']
            row[f'rejected_{name}'] = s['rejected_gate'] + s['rejected_disturbed']
    for key, c in doc['comparisons'].items():
        row[f'error_rms_deg_{key}'] = c['angle_deg']['rms']
        row[f'error_max_deg_{key}'] = c['angle_deg']['max']
        row[f'inside_3sigma_{key}'] = c['inside_3sigma']
    events = doc['events']
    row['events'] = len(events)
    for sev in ('info', 'warning', 'alarm'):
        row[f'events_{sev}'] = sum(e['severity'] == sev for e in events)
    return row


def replay_pass(pass_path: str, mission: str, out_dir: str, digest: str) -> dict[str, Any]:
    """Replay one pass into ``out_dir`` (runs on a worker); never raises.

    Returns:
        ``{'status': 'replayed', 'summary': …}`` or ``{'status': 'failed', 'error': …}``.
    """
    from replay.analysis.pass_replay import load_replay_inputs, run_replay
    from replay.outputs.replay_outputs import write_outputs

    try:
        res = run_replay(load_replay_inputs(Path(pass_path), Path(mission)))
        written = write_outputs(res, Path(out_dir))
    except Exception as err:  # a failed pass is a result for the catalog, not a crash
        # our own refusals are sentences; anything else is a defect, named by its class
        expected = isinstance(err, (IngestError, ValueError))
        error = str(err) if expected else f'{type(err).__name__}: {err}'
        # remembered with its inputs' digest: an unchanged bad pass is not tried again
        with atomic_output(Path(out_dir) / 'failure.json', 'w') as handle:
            json.dump({'digest': digest, 'error': error}, handle)
        return {'status': 'failed', 'error': error}
    (Path(out_dir) / 'failure.json').unlink(missing_ok=True)
    # the digest last: outputs without it are replayed again
    with atomic_output(Path(out_dir) / 'inputs.sha256', 'w') as handle:
        handle.write(digest + '\n')
    return {'status': 'replayed', 'summary': json.loads(Path(written['summary']).read_text())}


@dataclass
class ArchiveReport:
    """What one ``archive`` run did.

    Attributes:
        catalog: The catalog directory.
        outcomes: Per pass name: ``replayed``, ``skipped`` (unchanged) or ``failed``.
        errors: Per failed pass: its error.
        rows: The catalog's rows, in pass order.
        unchanged_failures: Failed passes not tried again (same inputs as when they failed).
        replayed_now: Passes sent to the workers in this run.
    """

    catalog: Path
    outcomes: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    rows: list[dict[str, Any]] = field(default_factory=list)
    unchanged_failures: list[str] = field(default_factory=list)
    replayed_now: int = 0

    def count(self, status: str) -> int:
        """How many passes ended with ``status``."""
        return sum(s == status for s in self.outcomes.values())


#: What a worker imports before its first pass: forked from a server that imported them once
#: (a spawned worker spends 1–2 s on these imports, as long as a whole 15-minute pass takes).
WARM_MODULES = ('replay.analysis.pass_replay', 'replay.outputs.replay_outputs')


def _client(scheduler: str | None, workers: int):
    import multiprocessing

    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    method = 'spawn'
    if 'forkserver' in multiprocessing.get_all_start_methods():
        import multiprocessing.forkserver

        method = 'forkserver'  # not fork: this process may hold threads (numba, the SDK)
        # started here with our modules: dask sets its own preload list, which only a server
        # not yet running would take
        multiprocessing.get_context(method).set_forkserver_preload(
            ['distributed', __name__, *WARM_MODULES]
        )
        multiprocessing.forkserver.ensure_running()
    with dask.config.set({'distributed.worker.multiprocessing-method': method}):
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    return Client(cluster), cluster


def _size(path: Path) -> int:
    """Bytes of a pass: a file, or a ROS 2 bag directory's files."""
    if path.is_dir():
        return sum(f.stat().st_size for f in path.rglob('*') if f.is_file())
    return path.stat().st_size


def archive(
    passes_dir: Path,
    mission: Path,
    catalog: Path,
    *,
    scheduler: str | None = None,
    workers: int = 2,
    progress: Callable[[str], None] | None = None,
) -> ArchiveReport:
    """Replay every changed pass of ``passes_dir`` and rewrite the catalog (see the module)."""
    say = progress or (lambda _msg: None)
    passes = find_passes(passes_dir)
    if not passes:
        msg = f'{passes_dir}: expected MCAP files, ROS bags or ROS 2 bag directories, found none'
        raise FileNotFoundError(msg)
    report = ArchiveReport(catalog)
    todo = []
    summaries: dict[str, dict | None] = {}
    for p in passes:
        name = p.name
        out = catalog / 'passes' / name
        digest = input_digest(p, mission)
        stamp, failure = out / 'inputs.sha256', out / 'failure.json'
        done = stamp.exists() and stamp.read_text().strip() == digest
        if done and (out / 'summary.json').exists():
            report.outcomes[name] = 'skipped'
            summaries[name] = json.loads((out / 'summary.json').read_text())
        elif failure.exists() and json.loads(failure.read_text())['digest'] == digest:
            report.outcomes[name] = 'failed'
            report.errors[name] = json.loads(failure.read_text())['error']
            report.unchanged_failures.append(name)
        else:
            todo.append((name, str(p), str(out), digest))
    say(f'{len(passes)} passes: {len(todo)} to replay, {len(passes) - len(todo)} unchanged')
    # largest first, so that no worker starts a long pass when the others are nearly done
    todo.sort(key=lambda t: -_size(Path(t[1])))
    report.replayed_now = len(todo)
    if todo:
        client, cluster = _client(scheduler, workers)
        try:
            futures = client.map(
                replay_pass, [t[1] for t in todo], [str(mission)] * len(todo),
                [t[2] for t in todo], [t[3] for t in todo], pure=False,
            )  # fmt: skip
            for (name, *_), result in zip(todo, client.gather(futures), strict=True):
                report.outcomes[name] = result['status']
                summaries[name] = result.get('summary')
                if result['status'] == 'failed':
                    report.errors[name] = result['error']
                say(f'{name}: {result["status"]}')
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    events = []
    for p in passes:
        name, doc = p.name, summaries.get(p.name)
        row: dict[str, Any] = {'pass': name, 'path': str(p), 'status': report.outcomes[name]}
        row['error'] = report.errors.get(name, '')
        if doc is not None:
            row.update(pass_row(doc))
            for e in doc['events']:
                events.append(
                    {
                        'pass': name,
                        **{k: e[k] for k in ('kind', 'start_ns', 'end_ns', 'severity', 'message')},
                        'channels': ','.join(e['channels']),
                    }
                )
        report.rows.append(row)
    write_catalog(catalog, report.rows, events)
    return report


def write_catalog(catalog: Path, rows: list[dict[str, Any]], events: list[dict[str, Any]]) -> None:
    """``passes.parquet``, ``events.parquet`` and ``catalog.sqlite``, each atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    catalog.mkdir(parents=True, exist_ok=True)
    # start_ns always: the catalog is indexed on it, even when no pass could be replayed
    columns = list(dict.fromkeys([*(k for r in rows for k in r), 'start_ns']))
    passes = pa.Table.from_pylist([{k: r.get(k) for k in columns} for r in rows])
    event_columns = ['pass', 'kind', 'start_ns', 'end_ns', 'severity', 'channels', 'message']
    ev = (
        pa.Table.from_pylist(events)
        if events
        else pa.table({k: pa.array([], pa.string()) for k in event_columns})
    )
    for table, name in ((passes, 'passes.parquet'), (ev, 'events.parquet')):
        with atomic_output(catalog / name) as handle:
            pq.write_table(table, handle)
    with tempfile.TemporaryDirectory(dir=catalog) as tmp:
        db = Path(tmp) / 'catalog.sqlite'
        with sqlite3.connect(db) as con:
            for table, name in ((passes, 'passes'), (ev, 'events')):
                cols = table.column_names
                con.execute(
                    f'CREATE TABLE {name} ({", ".join(_sql_column(table, c) for c in cols)})'
                )
                con.executemany(
                    f'INSERT INTO {name} VALUES ({", ".join("?" * len(cols))})',
                    [tuple(r[c] for c in cols) for r in table.to_pylist()],
                )
            con.execute('CREATE INDEX passes_start ON passes (start_ns)')
            con.execute('CREATE INDEX events_pass ON events (pass, start_ns)')
        con.close()
        db.replace(catalog / 'catalog.sqlite')


def _sql_column(table: Any, name: str) -> str:
    import pyarrow as pa

    t = table.schema.field(name).type
    kind = (
        'INTEGER'
        if pa.types.is_integer(t) or pa.types.is_boolean(t)
        else 'REAL'
        if pa.types.is_floating(t)
        else 'TEXT'
    )
    return f'"{name}" {kind}'


__all__ = [
    'STATUSES',
    'ArchiveReport',
    'archive',
    'find_passes',
    'input_digest',
    'pass_row',
    'replay_pass',
    'write_catalog',
]
