"""Inputs are regular files of a sane size: never a device, a pipe or a runaway file.

``/dev/zero`` given as an attitude file would be read until the kernel kills the process,
and a named pipe blocks forever: both are refused before a byte is read, with the file and
what was found. Size limits are set per kind of input (a mission file, an ephemeris, a
plan) far above any real one; logs have none (a day of telemetry is legitimately large).
"""

from __future__ import annotations

import stat
from pathlib import Path

from ingest.errors import IngestError

MiB = 1 << 20
#: The largest file of each kind marmotte reads whole: a factor of ten or more above the
#: largest real one (a day of 10 Hz attitude in AEM is ~90 MiB).
LIMITS = {
    'mission file': 16 * MiB,
    'packet layout': 16 * MiB,
    'attitude timeline': 16 * MiB,
    'sensor catalogue': 16 * MiB,
    'AEM': 1024 * MiB,
    'APM': 16 * MiB,
    'OEM': 1024 * MiB,
    'guidance plan': 256 * MiB,
    'magnetic model': 16 * MiB,
}


class InputFileError(IngestError, ValueError):
    """An input that is not a regular file, or far larger than its kind can be."""

    def __init__(self, path: Path, expected: str, found: str) -> None:
        self.path = path
        super().__init__(f'{path}: expected {expected}, found {found}')


def _kind_of(mode: int) -> str:
    for test, name in (
        (stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
        (stat.S_ISFIFO, 'a named pipe'), (stat.S_ISSOCK, 'a socket'), (stat.S_ISDIR, 'a directory'),
    ):  # fmt: skip
        if test(mode):
            return name
    return 'not a regular file'


def check_input_file(path: Path | str, what: str, *, directory_ok: bool = False) -> Path:
    """``path``, checked: a regular file within its kind's size limit.

    With ``directory_ok`` a directory passes too; the limit is ``LIMITS[what]`` (none for a
    kind not listed).

    Raises:
        FileNotFoundError: It does not exist.
        InputFileError: It is a device, a pipe, a socket (or a directory when not allowed),
            or larger than its limit.
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        msg = f'{path}: no such file or directory'
        raise FileNotFoundError(msg) from None
    if stat.S_ISDIR(st.st_mode) and directory_ok:
        return path
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(path, f'a regular file (a {what})', _kind_of(st.st_mode))
    limit = LIMITS.get(what)
    if limit is not None and st.st_size > limit:
        raise InputFileError(
            path, f'a {what} of at most {limit // MiB} MiB', f'{st.st_size / MiB:.0f} MiB'
        )
    return path


__all__ = ['LIMITS', 'InputFileError', 'check_input_file']
