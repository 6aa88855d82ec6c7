"""The ``marmotte`` command line.

Exit codes: 0 success; 1 the input is damaged or invalid (the message names the file and
where: a log, a mission file, a plan); 2 the command line is wrong; 3 a requested topic,
field or message type does not exist; 4 ``replay --fail-on SEVERITY`` found an event at or
above that severity (the outputs are written all the same); 5 ``replay --strict`` salvaged
a damaged pass (data was lost while reading; the outputs are written all the same, the
losses on stderr and in the report). Without ``--strict`` a salvaged replay exits 0: the
losses are findings about the pass, stated on stderr and in the report, not a failure.
Heavy modules are imported inside each command so that ``marmotte --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

_STARTED = time.perf_counter()  # for --profile: the imports before the first step

EXIT_OK = 0
EXIT_BAD_INPUT = 1
EXIT_USAGE = 2
EXIT_NOT_FOUND = 3
EXIT_EVENTS = 4
EXIT_SALVAGED = 5


def _fmt_ns(t_ns: int) -> str:
    from sensors.timescales import utc_text

    return '-' if t_ns == 0 else utc_text(t_ns, 9)


def _layouts(args: argparse.Namespace):
    """The packet layouts of ``--layout``, or ``None``."""
    from ingest.log_layout import read_layout

    return read_layout(args.layout) if getattr(args, 'layout', None) else None


def cmd_inspect(args: argparse.Namespace) -> int:
    """Print what a log holds."""
    from ingest.inspection import inspect_log

    if args.conventions:
        return _inspect_conventions(args)
    report = inspect_log(args.file, _layouts(args))
    if args.json:
        json.dump(report.as_dict(), sys.stdout, indent=2)
        sys.stdout.write('\n')
        return EXIT_OK
    out = sys.stdout
    out.write(f'file:      {report.path}\n')
    out.write(
        f'format:    {report.format}'
        + ('' if report.indexed is None else (' (indexed)' if report.indexed else ' (linear scan)'))
        + '\n'
    )
    out.write(f'messages:  {report.message_count}\n')
    out.write(f'start:     {_fmt_ns(report.start_ns)} ({report.start_ns} ns)\n')
    out.write(f'end:       {_fmt_ns(report.end_ns)} ({report.end_ns} ns)\n')
    out.write(f'duration:  {report.duration_s:.9f} s\n')
    out.write('channels:\n')
    width = max((len(c.topic) for c in report.channels), default=5)
    for c in report.channels:
        out.write(
            f'  {c.topic:<{width}}  {c.schema:<40} {c.encoding:<8} {c.count:>9} msgs  {c.rate_hz:10.3f} Hz'
            f'  gaps {c.gaps}  dup {c.duplicate_stamps}  back {c.backwards_in_file}\n'
        )
    if report.warnings:
        out.write('warnings:\n')
        for w in report.warnings:
            out.write(f'  - {w}\n')
    return EXIT_OK


def _inspect_conventions(args: argparse.Namespace) -> int:
    """Each attitude stream's quaternion reading, decided from the gyro (and its evidence)."""
    from replay.analysis.mission_draft import log_conventions

    found = log_conventions(args.file, getattr(args, 'layout', None))
    if args.json:
        doc = {name: {'topic': topic, **conv.as_dict()} for topic, name, conv in found}
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write('\n')
        return EXIT_OK
    if not found:
        sys.stdout.write('no attitude stream (QuaternionStamped, PoseStamped, Float64MultiArray)\n')
    for topic, _, conv in found:
        frame = f' of frame {conv.sensor_frame}' if conv.sensor_frame else ''
        sys.stdout.write(
            f'{topic}{frame}: {conv.direction}, scalar {conv.scalar} ({conv.source})\n'
        )
        sys.stdout.write(f'  {conv.detection.reason}\n')
        for e in conv.detection.evidence:
            sys.stdout.write(
                f'    {e.direction:<15} scalar {e.scalar:<5}  rate scatter {e.scatter_rad_s:.3e} rad/s'
                f'  bias {e.bias_rad_s:.3e} rad/s\n'
            )
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """Write decoded columns of the chosen topics."""
    from ingest.atomic import refuse_overwrite_input
    from ingest.export import export_streams
    from ingest.read import read_pass
    from ingest.stream import TimeBasis

    refuse_overwrite_input(args.output, [args.file])
    fields = args.field or None
    layouts = _layouts(args)
    p = read_pass(
        args.file, args.topic, fields, time_basis=TimeBasis(args.time_basis),
        types=args.types or (), layouts=layouts,
    )  # fmt: skip
    missing = [t for t in args.topic if t not in p.streams]
    if missing:
        from ingest.inspection import inspect_log

        channels = inspect_log(args.file, layouts).as_dict()['channels']
        topics = sorted({c['topic'] for c in channels})
        sys.stderr.write(
            f'marmotte: {Path(args.file).name}: topic {missing[0]!r} not found; the log has '
            f'{len(topics)} topics: {", ".join(topics) or "none"}\n'
        )
        return EXIT_NOT_FOUND
    written = export_streams([p.streams[t] for t in args.topic], args.output, args.format)
    for w in p.warnings:
        sys.stderr.write(f'warning: {w}\n')
    for path in written:
        sys.stdout.write(f'{path}\n')
    return EXIT_OK


def cmd_convert(args: argparse.Namespace) -> int:
    """Write a log in another format (MCAP, ROS 1 bag, ROS 2 bag), packets and tables into MCAP."""
    from ingest.convert import convert_log

    done = convert_log(
        args.file, args.output, target=args.to, layouts=_layouts(args), types=args.types or ()
    )
    for w in done.warnings:
        sys.stderr.write(f'warning: {w}\n')
    sys.stdout.write(
        f'{done.path} ({done.target}): {done.messages} messages on {done.channels} channels\n'
    )
    return EXIT_OK


def _steps(args: argparse.Namespace, title: str, total: int):
    """A progress bar over a job's steps on stderr (silent with --quiet or --json)."""
    from replay.step_progress import StepProgress

    quiet = getattr(args, 'quiet', False) or getattr(args, 'json', False)
    return StepProgress(title, total, enabled=not quiet)


def cmd_demo(args: argparse.Namespace) -> int:
    """Simulate the leo scenario with a planted bias step, replay it, and say where the report is."""
    from replay.compile_ahead import begin

    # on a cold cache the kernels are compiled in a second process while this one simulates
    with begin() as ahead:
        from replay.demo import DEMO_STEPS, run_demo

        with _steps(args, 'demo', DEMO_STEPS) as step:
            lines = run_demo(Path(args.out), progress=ahead.gate(step))
    for line in lines:
        sys.stdout.write(line + '\n')
    return EXIT_OK


def cmd_simulate(args: argparse.Namespace) -> int:
    """Write a simulated pass with its mission file and what was planted."""
    from replay.simulation.pass_writer import write_pass

    if args.series is not None:
        return _simulate_series(args)
    planted = (
        tuple(a for a in (args.plant or '').split(',') if a) if args.plant is not None else None
    )
    with _steps(args, f'simulate {args.scenario}', 2) as step:
        path, mission, truth = write_pass(
            args.scenario, Path(args.output), fmt=args.format, planted=planted,
            duration_s=args.duration, seed=args.seed, progress=step,
            three_setpoint=args.three_setpoint,
        )  # fmt: skip
    sys.stdout.write(f'{path}\n{mission}\n')
    for kind in truth.anomalies:
        sys.stdout.write(f'planted: {kind}\n')
    return EXIT_OK


def _simulate_series(args: argparse.Namespace) -> int:
    """``simulate leo --series N -o DIR``: clean passes with a drifting gyro bias."""
    from replay.simulation.pass_writer import write_leo_series

    if args.scenario != 'leo' or args.plant or args.format != 'mcap':
        sys.stderr.write('marmotte simulate: --series takes the leo scenario, MCAP, no --plant\n')
        return EXIT_USAGE
    drift = tuple(float(x) for x in args.bias_drift.split(','))
    if len(drift) != 3:
        sys.stderr.write('marmotte simulate: --bias-drift takes three rad/s values: x,y,z\n')
        return EXIT_USAGE
    passes, mission, _ = write_leo_series(
        Path(args.output), args.series, duration_s=args.duration or 1200.0,
        interval_s=args.interval, bias_drift_rad_s=drift, seed=args.seed or 100,
    )  # fmt: skip
    for path in passes:
        sys.stdout.write(f'{path}\n')
    sys.stdout.write(f'{mission}\n')
    return EXIT_OK


def cmd_replay(args: argparse.Namespace) -> int:
    """Replay a pass against its mission file and write summary, MCAP, AEM and report."""
    from replay.compile_ahead import begin

    with begin() as ahead:  # on a cold cache, started before the imports below
        from replay.analysis.pass_replay import REPLAY_STEPS, load_replay_inputs, run_replay
        from replay.outputs.replay_outputs import OUTPUT_STEPS, write_outputs
        from replay.shared.events import Severity

        started = time.perf_counter() - _STARTED
        with _steps(args, 'replay', 1 + REPLAY_STEPS + OUTPUT_STEPS) as step:
            gate = ahead.gate(step)
            step('read the pass')
            inputs = load_replay_inputs(Path(args.file), Path(args.config))
            res = run_replay(inputs, progress=gate)
            written = write_outputs(res, Path(args.out), progress=gate)
    if args.profile:
        sys.stderr.write(
            _profile_text({'start-up (imports)': started, **step.durations}, step.peak_mb)
        )
        if ahead.waited_s:  # a cold numba cache: the steps waited for the compiling children
            sys.stderr.write(
                f"  steps waiting for numba's first compilation (child processes): "
                f'{ahead.waited_s:.3f} s\n'
            )
    for w in res.inputs.recorded.warnings:  # salvaged data is said where it is seen, always
        sys.stderr.write(f'marmotte replay: warning: {w}\n')
    if not (args.quiet or args.json):
        for conv in res.inputs.conventions.values():
            sys.stderr.write(
                f'marmotte replay: {conv.stream} read as {conv.direction}, scalar {conv.scalar} '
                f'({conv.source}; {conv.detection.reason})\n'
            )
    if args.json:  # the document just written
        sys.stdout.write(Path(written['summary']).read_text(encoding='utf-8'))
    elif not args.quiet:
        t0 = int(res.fi.t_ns[0])
        for e in res.events:
            sys.stdout.write(
                f'[{e.severity.name.lower()}] {e.kind} at {(e.start_ns - t0) * 1e-9:.1f} s: {e.message}\n'
            )
        for path in written.values():
            sys.stdout.write(f'{path}\n')
    if args.fail_on is not None:
        floor = Severity[args.fail_on.upper()]
        if any(e.severity >= floor for e in res.events):
            return EXIT_EVENTS
    if args.strict and res.inputs.recorded.warnings:
        return EXIT_SALVAGED
    return EXIT_OK


def _profile_text(durations: dict[str, float], peak_mb: dict[str, float] | None = None) -> str:
    """``--profile``: each step's wall time and share, and the process's peak resident memory.

    With ``peak_mb`` (per step, at its end), the peak as it grew: where the memory went.
    """
    from replay.step_progress import peak_resident_mb

    peak_mb = peak_mb or {}
    total = sum(durations.values())
    lines = ['marmotte replay: profile (wall time of each step; peak resident memory at its end)']
    for name, dt in durations.items():
        peak = f'  {peak_mb[name]:6,.0f} MB' if name in peak_mb else ''
        lines.append(f'  {name:<42} {dt:7.3f} s  {100 * dt / total if total else 0:5.1f} %{peak}')
    lines.append(f'  {"total":<42} {total:7.3f} s')
    lines.append(f'  peak resident memory {peak_resident_mb():,.0f} MB')
    return '\n'.join(lines) + '\n'


def cmd_draft_mission(args: argparse.Namespace) -> int:
    """Write a mission file for a log from the log alone."""
    from ingest.atomic import atomic_output, refuse_overwrite_input
    from replay.analysis.mission_draft import draft_mission

    out = Path(args.mission_out)
    refuse_overwrite_input(out, [args.file])
    if out.exists() and not args.force:
        msg = f'{out}: expected a new file, found one already there (--force replaces it)'
        raise OutputPathError(msg)
    if out.parent != Path() and not out.parent.is_dir():
        msg = f'{out}: expected a file in an existing directory, found no {out.parent}'
        raise OutputPathError(msg)
    draft = draft_mission(Path(args.file), args.layout)
    with atomic_output(out, 'w') as fh:
        fh.write(draft.text)
    if not args.quiet:
        for line in draft.decisions:
            sys.stderr.write(f'marmotte draft-mission: {line}\n')
    sys.stdout.write(f'{out}\n')
    return EXIT_OK


def cmd_archive(args: argparse.Namespace) -> int:
    """Replay every changed pass of a directory on Dask and rewrite the catalog."""
    from replay.archive.pass_archive import archive

    say = None if args.quiet else (lambda msg: sys.stderr.write(msg + '\n'))
    report = archive(
        Path(args.passes), Path(args.config), Path(args.out),
        scheduler=args.scheduler, workers=args.workers, progress=say,
    )  # fmt: skip
    sys.stdout.write(
        f'{len(report.outcomes)} passes: {report.count("replayed")} replayed, '
        f'{report.count("skipped")} unchanged, {report.count("failed")} failed\n'
    )
    for name, error in report.errors.items():
        sys.stdout.write(f'failed: {name}: {error}\n')
    sys.stdout.write(f'{Path(args.out) / "passes.parquet"}\n')
    if report.errors:
        # the failure on stderr too, in one line: stdout is the batch's report
        name, error = next(iter(report.errors.items()))
        sys.stderr.write(
            f'marmotte: {args.passes}: {len(report.errors)} of {len(report.outcomes)} passes '
            f'failed, the first: {name}: {error}\n'
        )
    return EXIT_BAD_INPUT if report.errors else EXIT_OK


def cmd_serve(args: argparse.Namespace) -> int:
    """Play a replay (or an MCAP) to Foxglove WebSocket clients until interrupted."""
    import ipaddress
    import time

    from replay.console.pass_server import Player, load_recording, serve_paths

    try:
        loopback = ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        loopback = args.host == 'localhost'
    if not loopback:
        sys.stderr.write(
            f'marmotte serve: warning: listening on {args.host}, reachable from other machines; '
            'the pass is served without authentication\n'
        )
    from replay.console.log_rate import quiet_server_logging

    quiet_server_logging()  # before the server starts: its warnings rate-limited on stderr
    paths = serve_paths(Path(args.target))
    damage: list = []
    recording = load_recording(paths, damage)
    for w in damage:  # served all the same: what was lost is said, with its offset
        sys.stderr.write(f'marmotte serve: warning: {w}\n')
    try:
        player = Player(
            recording, host=args.host, port=args.port, speed=args.speed, loop=args.loop,
            backlog=args.backlog, playing=args.play, max_clients=args.max_clients,
            max_buffer_bytes=args.max_buffer_mb << 20,
        )  # fmt: skip
    except OSError as err:
        sys.stderr.write(f'marmotte serve: cannot listen on {args.host}:{args.port} ({err})\n')
        return EXIT_BAD_INPUT
    console = None
    if Path(args.target).is_dir() and args.http_port >= 0:
        from replay.console.console_page import ConsoleServer

        try:
            console = ConsoleServer(Path(args.target), args.host, args.http_port, player.port)
        except OSError as err:
            player.close()
            sys.stderr.write(
                f'marmotte serve: cannot listen on {args.host}:{args.http_port} for the console ({err})\n'
            )
            return EXIT_BAD_INPUT
    start, end = recording.span
    sys.stdout.write(
        f'serving {len(recording.data)} messages on {len(recording.channels)} channels '
        f'({(end - start) * 1e-9:.1f} s) from {", ".join(map(str, paths))}\n'
        f'ws://{args.host}:{player.port} (Foxglove: Open connection, Foxglove WebSocket)\n'
    )
    if console is not None:
        sys.stdout.write(f'console: http://{args.host}:{console.port}/\n')
    sys.stdout.flush()
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        player.close()
        if console is not None:
            console.close()
    return EXIT_OK


def cmd_trend(args: argparse.Namespace) -> int:
    """Plot quantities across the passes of a catalog."""
    from replay.archive.pass_trend import write_trend

    out = write_trend(Path(args.catalog), Path(args.output) if args.output else None)
    sys.stdout.write(f'{out}\n')
    return EXIT_OK


def cmd_reconstruct(args: argparse.Namespace) -> int:
    """Resolve the three control sensors of a pass into an attitude series, or filter it."""
    import numpy as np

    if args.smooth and args.filter != 'ekf':
        sys.stderr.write(
            'marmotte reconstruct: --smooth needs --filter ekf (the UKF has no smoother)\n'
        )
        return EXIT_USAGE
    if args.filter is not None:
        from replay.analysis.filtered_reconstruction import run_filtered

        est, written = run_filtered(
            Path(args.file), Path(args.config), Path(args.output),
            method=args.filter, smooth=args.smooth,
        )  # fmt: skip
        s3 = np.degrees(3 * np.median(est.attitude_sigma, axis=0))
        sys.stdout.write(
            f'{est.t_ns.size} steps, {est.method}{" + RTS smoother" if est.smoothed else ""}: '
            f'median 3σ [{s3[0]:.4f}, {s3[1]:.4f}, {s3[2]:.4f}] deg; final bias '
            f'{np.round(est.bias[-1] * 1e6, 2).tolist()} µrad/s\n'
        )
        for path in written:
            sys.stdout.write(f'{path}\n')
        return EXIT_OK
    from replay.analysis.reconstruct_command import run

    series, written = run(Path(args.file), Path(args.config), Path(args.output))
    counts = np.bincount(series.status, minlength=5)
    sys.stdout.write(
        f'{len(series)} epochs: {counts[0]} solved, {counts[1]} ambiguous, {counts[2]} without solution, '
        f'{counts[3]} ill-posed, {counts[4]} not controllable\n'
    )
    for path in written:
        sys.stdout.write(f'{path}\n')
    return EXIT_OK


def cmd_plan(args: argparse.Namespace) -> int:
    """Run a guidance plan's planner and write the impulses."""
    from replay.guidance.plan_command import run

    plan, written = run(Path(args.config), Path(args.output))
    imp = plan.impulses
    assert imp is not None
    # a grid LP leaves exact zeros and the primer iteration vanishing impulses: count the rest
    shown = imp.significant()
    left = imp.t_s.size - shown.t_s.size
    sys.stdout.write(
        f'{plan.planner.get("method")}: {shown.t_s.size} impulses'
        + (f' ({left} below 1e-3 of the largest not counted)' if left else '')
        + f', L1 {imp.cost_l1:.4f} m/s, L2 {imp.cost_l2:.4f} m/s\n'
    )
    for t, dv in zip(shown.t_s, shown.dv_lvlh, strict=True):
        sys.stdout.write(
            f'  t = {t:10.1f} s  dv_lvlh = [{dv[0]:+.4f}, {dv[1]:+.4f}, {dv[2]:+.4f}] m/s\n'
        )
    sys.stdout.write(f'{written}\n')
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command (``replay.cli_arguments``), bound to its function."""
    from replay.cli_arguments import command_parser

    commands = {
        'archive': cmd_archive,
        'convert': cmd_convert,
        'demo': cmd_demo,
        'draft-mission': cmd_draft_mission,
        'export': cmd_export,
        'inspect': cmd_inspect,
        'plan': cmd_plan,
        'reconstruct': cmd_reconstruct,
        'replay': cmd_replay,
        'serve': cmd_serve,
        'simulate': cmd_simulate,
        'trend': cmd_trend,
    }
    return command_parser(commands)


EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a process ended by Ctrl-C


def check_output_directory(path: Path) -> None:
    """Refuse, before any work, an output directory that cannot be made or written.

    Raises:
        OutputPathError: ``path`` is an existing non-directory, or one of its parents is.
    """
    problem = None
    if path.exists() and not path.is_dir():
        problem = 'found an existing file'
    else:
        parent = next((p for p in path.parents if p.exists()), None)
        if parent is not None and not parent.is_dir():
            problem = f'but {parent} is a file'
        elif parent is not None and not os.access(parent, os.W_OK):
            problem = f'but {parent} is not writable'
    if problem is not None:
        msg = f'{path}: expected an output directory, {problem}'
        raise OutputPathError(msg)


class OutputPathError(Exception):
    """An output path the command cannot write (a usage error: exit 2)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (130 after Ctrl-C, with no traceback)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        sys.stderr.write('\nmarmotte: interrupted\n')
        return EXIT_INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from ingest.errors import FieldError, IngestError, MissingTypeError
    from sensors.errors import SensorError

    try:
        if getattr(args, 'out', None) is not None:
            check_output_directory(Path(args.out))
        return int(args.func(args))
    except OutputPathError as err:
        sys.stderr.write(f'marmotte: {err}\n')
        return EXIT_USAGE
    except (FieldError, MissingTypeError) as err:
        sys.stderr.write(f'marmotte: {err}\n')
        return EXIT_NOT_FOUND
    except (IngestError, SensorError, ValueError) as err:
        sys.stderr.write(f'marmotte: {err}\n')
        return EXIT_BAD_INPUT
    except OSError as err:  # a sentence, not the errno's repr
        if err.strerror:
            where = f'{err.filename}: ' if err.filename else ''
            text = f'{where}{err.strerror[0].lower()}{err.strerror[1:]}'
        else:
            text = str(err) or type(err).__name__  # our own raises carry a sentence
        sys.stderr.write(f'marmotte: {text}\n')
        return EXIT_BAD_INPUT
    except (ArithmeticError, MemoryError, RuntimeError, TypeError, KeyError, IndexError) as err:
        # a defect or an input no check caught: one line, never a traceback (MARMOTTE_DEBUG=1
        # shows it)
        if os.environ.get('MARMOTTE_DEBUG'):
            raise
        sys.stderr.write(
            f'marmotte: {args.command}: {type(err).__name__}: {err} (an input no check caught, '
            'or a defect: please report it with MARMOTTE_DEBUG=1 output)\n'
        )
        return EXIT_BAD_INPUT


if __name__ == '__main__':
    sys.exit(main())
