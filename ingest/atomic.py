"""Atomic output files: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


@contextlib.contextmanager
def atomic_output(path: Path | str, mode: str = 'wb') -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` only when the block ends without error.

    The temporary file lives in the target's directory so that the final ``os.replace`` is a
    rename on one file system. If the block raises, the temporary file is removed and any
    existing ``path`` is left untouched.

    Args:
        path: The final output path.
        mode: ``'wb'`` or ``'w'``.

    Yields:
        The open temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    tmp = Path(tmp_name)
    try:
        # mkstemp makes the file 0600; the output gets what any new file would (0666 & ~umask)
        os.fchmod(fd, 0o666 & ~_umask())
        encoding = None if 'b' in mode else 'utf-8'
        with os.fdopen(fd, mode, encoding=encoding) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)  # reading the umask means setting it: put it straight back
    os.umask(mask)
    return mask


def refuse_overwrite_input(output: Path | str, inputs: list[Path | str]) -> None:
    """Raise ``ValueError`` if ``output`` is one of the inputs (we never write over an input).

    Args:
        output: The output path.
        inputs: Input paths.

    Raises:
        ValueError: If the output resolves to an input.
    """
    out = Path(output).resolve()
    for item in inputs:
        if Path(item).resolve() == out:
            msg = f'{Path(output).name}: expected an output path distinct from the inputs, found the input itself'
            raise ValueError(msg)
