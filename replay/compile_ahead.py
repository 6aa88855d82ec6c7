"""The replay's numba kernels compiled in two child processes while the command reads the pass.

A fresh install has an empty numba cache, and the first replay used to compile the filter's
tree of kernels (about 10 s on one core, nearly all of it numba's own type inference and
lowering: the LLVM optimization level changes nothing) only once it reached the filter, after
reading and simulating on that same core while the machine's other core idled. ``marmotte
demo`` and ``marmotte replay`` now start, when that cache is cold, two children (``python -P
-m replay.compile_ahead 0`` and ``1``, importing the very files the command imported) that
compile the kernels in the order the replay needs them and write them to numba's cache: the
same cache the command reads, ``NUMBA_CACHE_DIR`` being inherited. Before each step the
command waits for that step's kernels, then loads them from the cache in milliseconds
instead of compiling them itself.

A child says ``ready <step>`` (or ``failed <step>``) on its stdout as each group is done;
anything it cannot do (a kernel that does not compile there, the child killed) only means the
command compiles that kernel itself, as it would without the children. The signatures below
are the argument types the replay passes; ``tests/replay/cli/test_compile_ahead.py`` replays
a pass after the children and fails if the replay compiled any of these kernels again.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

# the longest a step waits for its kernels (a child that hangs must not hang the command):
# well above the filter tree's compilation, ~10 s on one of this machine's cores
WAIT_LIMIT_S = 300.0


@dataclass(frozen=True)
class KernelGroup:
    """The kernels a replay step needs first, as (module, function, signature) triples.

    ``step`` is the name the replay announces to its progress as the step begins.
    """

    step: str
    kernels: tuple[tuple[str, str, Callable[[], tuple]], ...]

    def compile(self) -> None:
        """Compile (or load from numba's cache) each kernel for its signature."""
        for module, name, signature in self.kernels:
            getattr(importlib.import_module(module), name).compile(signature())


def _arrays():
    """Numba's C-contiguous array type builder and its scalar types."""
    from numba import types

    def a(dtype, ndim: int):
        return types.Array(dtype, ndim, 'C')

    return a, types.float64, types.int64, types.int8, types.boolean, types


def _mekf_segment() -> tuple:
    """The arguments ``attitude_filter.run_mekf`` passes ``mekf_kernel.mekf_segment``."""
    a, f8, i8, i1, b1, types = _arrays()
    out = types.Tuple((
        a(f8, 2), a(f8, 2), a(f8, 3), a(f8, 2), a(f8, 2), a(f8, 3), a(f8, 3),
        a(f8, 3), a(f8, 2), a(i1, 2),
    ))  # fmt: skip
    return (
        i8, i8, a(i8, 1), a(f8, 1), a(f8, 2),  # k0, k_end, t_ns, dts, gyro
        a(i8, 1), a(f8, 3), a(f8, 3), a(f8, 4), a(f8, 3),  # kind, z, reference, covariance, planes
        a(i1, 2), a(b1, 1), a(f8, 1), a(f8, 1),  # usable, heading_only, vertical, gates
        f8, f8, a(f8, 1), a(f8, 1), a(b1, 1),  # gyro and bias noise, kicks, solvable
        i8, i8, i8, a(f8, 1), a(f8, 1), a(f8, 2), out,  # reinit, t_last, n_scale, q, b, p, out
    )  # fmt: skip


def _rts_loop() -> tuple:
    """The arguments ``attitude_smoother.rts_smooth`` passes ``mekf_kernel.rts_loop``."""
    a, f8, *_ = _arrays()
    return (a(f8, 2), a(f8, 2), a(f8, 3), a(f8, 2), a(f8, 2), a(f8, 3), a(f8, 3))  # …, P_p, Φ


def _slerp_eval() -> tuple:
    a, f8, i8, *_ = _arrays()
    return (a(f8, 1), a(f8, 2), a(f8, 2), a(i8, 1), a(f8, 1))


def _local_orbital() -> tuple:
    a, f8, i8, *_ = _arrays()
    return (a(f8, 2), a(f8, 2), a(f8, 2), i8, a(f8, 2))


def _continuous_nan() -> tuple:
    a, f8, *_ = _arrays()
    return (a(f8, 2),)


def _dop853_dense() -> tuple:
    a, f8, *_ = _arrays()
    return (a(f8, 1), a(f8, 1), a(f8, 1), a(f8, 2), a(f8, 3), a(f8, 1))


def _transition() -> tuple:
    a, f8, i8, *_ = _arrays()
    v, m = a(f8, 1), a(f8, 2)
    return (v, v, v, f8, i8, m, m, v, v, v, m)  # q, c, gyro, dt, n_scale, Φ, I, scratch


def _observation() -> tuple:
    a, f8, i8, _, b1, _ = _arrays()
    v, m = a(f8, 1), a(f8, 2)
    return (i8, v, v, v, m, b1, v, v, m, m, m, v, v)  # kind … vertical, y, h, scratch


def _update() -> tuple:
    a, f8, i8, *_ = _arrays()
    m, v = a(f8, 2), a(f8, 1)
    return (m, m, v, i8, m, f8, m, m, m, m, v, m, m)  # P, h, y, rows, R, gate, scratch


def _propagate_covariance() -> tuple:
    a, f8, *_ = _arrays()
    return (a(f8, 2), a(f8, 2), a(f8, 2), a(f8, 2), f8, f8, f8)


def _corrected() -> tuple:
    a, f8, *_ = _arrays()
    v = a(f8, 1)
    return (v, v, v, v, v)  # q, c, δx, scratch


_MEKF = 'reconstruct.mekf_kernel'
_ATTITUDE = 'replay.prediction.attitude_kernels'

# Two children (lanes), each compiling its groups in the order the replay reaches them. The
# filter's tree is most of the work: the first lane compiles the update, the propagation and
# then the segment, while the second compiles the segment's other callees, which the first
# then finds in the cache (numba looks there before compiling a callee), then the later
# steps' kernels. Balanced so that each callee is in the cache before the segment needs it
# (measured here: the update 1.6 s, the observation 1.7 s, the propagation 1.7 s).
KERNEL_LANES = (
    (
        KernelGroup(
            'filter',
            (
                (_MEKF, '_update', _update),
                (_MEKF, '_transition', _transition),
                (_MEKF, 'mekf_segment', _mekf_segment),
            ),
        ),
    ),
    (
        KernelGroup(
            'filter updates',  # not a step: the first lane's segment waits on nothing
            (
                (_MEKF, '_observation', _observation),
                (_MEKF, '_propagate_covariance', _propagate_covariance),
                (_MEKF, '_corrected', _corrected),
            ),
        ),
        KernelGroup('smoother', ((_MEKF, 'rts_loop', _rts_loop),)),
        KernelGroup(
            'prediction and comparisons',
            (
                (_ATTITUDE, 'slerp_eval', _slerp_eval),
                (_ATTITUDE, 'local_orbital', _local_orbital),
                (_ATTITUDE, 'continuous_nan', _continuous_nan),
                ('sensors.orbit_kernels', 'dop853_dense', _dop853_dense),
            ),
        ),
    ),
)
KERNEL_GROUPS = tuple(g for lane in KERNEL_LANES for g in lane)


def filter_kernels_cached() -> bool:
    """Whether numba's cache holds the filter's kernel for this source (False when unsure).

    Reads the kernel's cache index the way numba does (private to numba, hence the guard):
    an index written for another version of the source reads as empty.
    """
    try:
        from numba import config

        if config.DISABLE_JIT:
            return True  # nothing to compile
        from reconstruct.mekf_kernel import mekf_segment

        return bool(mekf_segment._cache._cache_file._load_index())
    except Exception:  # numba's internals moved: compile ahead to be safe
        return False


def _same_modules() -> dict[str, str]:
    """The environment for a child that imports the very files this process imported.

    numba keys its cache by a kernel's source file: a child importing another copy of the
    package (a checkout in the working directory beside an installed one) would fill a cache
    this process never reads.
    """
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])  # the folder holding replay/, reconstruct/
    env = os.environ.copy()
    env['PYTHONPATH'] = os.pathsep.join([root, *filter(None, [env.get('PYTHONPATH')])])
    return env


class CompileAhead:
    """The children compiling ``KERNEL_LANES``, one per lane, and the steps they have done.

    Args:
        commands: The children's command lines, one per lane (by default ``python -m
            replay.compile_ahead <lane>``).
    """

    def __init__(self, commands: list[list[str]] | None = None) -> None:
        self._done: set[str] = set()
        self._changed = threading.Condition()
        self.waited_s = 0.0  # how long the command's steps waited for the children, in all
        if commands is None:
            # -P: not the working directory first (a checkout there would be another copy of
            # these modules, cached apart); the folder this module was imported from instead
            commands = [
                [sys.executable, '-P', '-m', 'replay.compile_ahead', str(i)]
                for i in range(len(KERNEL_LANES))
            ]
        quiet = {'stdin': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL}
        self._children = [
            subprocess.Popen(c, stdout=subprocess.PIPE, text=True, env=_same_modules(), **quiet)
            for c in commands
        ]
        self._readers = [
            threading.Thread(target=self._read, args=(child, lane), daemon=True)
            for child, lane in zip(self._children, KERNEL_LANES, strict=True)
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, child: subprocess.Popen, lane: tuple[KernelGroup, ...]) -> None:
        """Collect a child's ``ready``/``failed`` lines; once it exits, its whole lane is done."""
        for line in child.stdout:
            _, _, step = line.strip().partition(' ')
            with self._changed:
                self._done.add(step)
                self._changed.notify_all()
        with self._changed:  # a child that died early: the command compiles the rest itself
            self._done.update(g.step for g in lane)
            self._changed.notify_all()

    def wait(self, step: str) -> None:
        """Return once the children are done with ``step``'s kernels (at once for other steps).

        Also returns once the child of that step's lane has exited, or after ``WAIT_LIMIT_S``:
        the command then compiles what is missing itself.
        """
        if step not in {g.step for g in KERNEL_GROUPS}:
            return
        since = time.perf_counter()
        with self._changed:
            self._changed.wait_for(lambda: step in self._done, WAIT_LIMIT_S)
        self.waited_s += time.perf_counter() - since

    def gate(self, progress: Callable[[str], None]) -> Callable[[str], None]:
        """``progress`` that, as each step begins, waits for that step's kernels."""

        def step(name: str) -> None:
            progress(name)  # the wait is part of the step's time
            self.wait(name)

        return step

    def close(self) -> None:
        """Stop the children still compiling (numba writes its cache atomically)."""
        for child in self._children:
            if child.poll() is None:
                child.terminate()
        for child, reader in zip(self._children, self._readers, strict=True):
            try:
                child.wait(5)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()
            reader.join()  # the child gone, its reader is at the end of its output
            child.stdout.close()

    def __enter__(self) -> CompileAhead:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class _Warm:
    """What ``begin`` gives on a warm cache: no child, progress unchanged."""

    waited_s = 0.0

    def gate(self, progress: Callable[[str], None]) -> Callable[[str], None]:
        return progress

    def close(self) -> None:
        pass

    def __enter__(self) -> _Warm:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def begin() -> CompileAhead | _Warm:
    """Children compiling the replay's kernels when numba's cache is cold, to be closed after.

    With the cache warm (the usual case after the first run) no child is started and the
    gate gives progress back unchanged (``_Warm``).
    """
    return _Warm() if filter_kernels_cached() else CompileAhead()


def main(argv: list[str] | None = None) -> int:
    """Compile one lane's groups in order, saying ``ready <step>`` or ``failed <step>`` as each ends."""
    args = sys.argv[1:] if argv is None else argv
    try:
        lanes = [KERNEL_LANES[int(args[0])]] if args else KERNEL_LANES
        for group in (g for lane in lanes for g in lane):
            try:
                group.compile()
                said = 'ready'
            except Exception:  # the command compiles that kernel itself
                said = 'failed'
            print(f'{said} {group.step}', flush=True)
    except (KeyboardInterrupt, BrokenPipeError):  # Ctrl-C, or the command already gone
        return 130
    except (ValueError, IndexError):
        sys.stderr.write(
            f'python -m replay.compile_ahead: expected a lane 0-{len(KERNEL_LANES) - 1}, got {args[0]!r}\n'
        )
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())

__all__ = [
    'KERNEL_GROUPS',
    'KERNEL_LANES',
    'CompileAhead',
    'KernelGroup',
    'begin',
    'filter_kernels_cached',
]
