"""A replay's outputs as one consistent set: a manifest written last, stale temporaries swept.

Each output is written atomically (``ingest.atomic``), but a run killed between two of them
would leave a mixed set: a new ``summary.json`` beside an older ``replay.mcap``. So the
set has a manifest, ``manifest.json``, removed before the first output is written and
written after the last: the run's id, and each file with its size and SHA-256. A directory
whose manifest is missing, or whose files do not match it, is not a complete set, and
``check_output_set`` says which file is off. Temporaries a killed run left behind
(``.summary.json.*.tmp`` and the like, the atomic writer's names for these outputs) are
removed when the next run starts.
"""

from __future__ import annotations

import hashlib
import json
import uuid
from datetime import UTC, datetime
from pathlib import Path

from ingest.atomic import atomic_output

MANIFEST = 'manifest.json'
OUTPUT_NAMES = (
    'summary.json', 'replay.mcap', 'attitude.aem', 'report.html', 'console.json',
    'foxglove-layout.json', 'predicted.aem',
)  # fmt: skip


def new_run_id() -> str:
    """A fresh run id (32 hex digits)."""
    return uuid.uuid4().hex


def begin_output_set(out: Path) -> list[Path]:
    """Before the first output: the old manifest removed, stale temporaries swept (returned)."""
    (out / MANIFEST).unlink(missing_ok=True)
    swept = []
    for name in (*OUTPUT_NAMES, MANIFEST):
        for tmp in out.glob(f'.{name}.*.tmp'):
            tmp.unlink(missing_ok=True)
            swept.append(tmp)
    return swept


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open('rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


def finish_output_set(out: Path, run_id: str, written: dict[str, Path]) -> Path:
    """After the last output: the manifest of the set."""
    doc = {
        'run_id': run_id,
        'written_utc': datetime.now(UTC).strftime('%Y-%m-%dT%H:%M:%SZ'),
        'files': {
            p.name: {'bytes': p.stat().st_size, 'sha256': _sha256(p)} for p in written.values()
        },
    }
    with atomic_output(out / MANIFEST, 'w') as fh:
        json.dump(doc, fh, indent=2)
        fh.write('\n')
    return out / MANIFEST


def check_output_set(out: Path) -> list[str]:
    """What keeps ``out`` from being a complete set (empty: complete and consistent)."""
    path = out / MANIFEST
    if not path.is_file():
        return [f'{out}: no {MANIFEST}: the replay that wrote it did not finish']
    try:
        files = json.loads(path.read_text(encoding='utf-8'))['files']
    except (ValueError, KeyError, TypeError) as err:
        return [f'{path}: unreadable manifest ({err})']
    problems = []
    for name, entry in files.items():
        f = out / name
        if not f.is_file():
            problems.append(f'{f}: listed in {MANIFEST}, missing')
        elif f.stat().st_size != entry.get('bytes') or _sha256(f) != entry.get('sha256'):
            problems.append(f'{f}: not the file {MANIFEST} lists (written by another run)')
    return problems


__all__ = [
    'MANIFEST',
    'OUTPUT_NAMES',
    'begin_output_set',
    'check_output_set',
    'finish_output_set',
    'new_run_id',
]
