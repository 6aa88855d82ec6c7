"""The ``marmotte`` command line's arguments: every subcommand, its options, their help.

``replay.cli`` binds each subcommand to the function that runs it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from typing import Any

#: Each subcommand's function, by name.
Commands = Mapping[str, Callable[[argparse.Namespace], int]]


def command_parser(commands: Commands) -> argparse.ArgumentParser:
    """The argument parser of every command, each bound to its function in ``commands``."""
    parser = argparse.ArgumentParser(
        prog='marmotte',
        description='Replay recorded spacecraft telemetry (MCAP, ROS 1 and ROS 2 bags) and reconstruct attitude.',
    )
    parser.add_argument('--version', action='version', version=f'marmotte {_version()}')
    sub = parser.add_subparsers(dest='command', required=True)

    _inspect_arguments(sub, commands)
    _export_arguments(sub, commands)
    _convert_arguments(sub, commands)
    _reconstruct_arguments(sub, commands)
    _plan_arguments(sub, commands)
    _simulate_arguments(sub, commands)
    _replay_arguments(sub, commands)
    _draft_mission_arguments(sub, commands)
    _archive_arguments(sub, commands)
    _serve_arguments(sub, commands)
    _trend_arguments(sub, commands)
    _demo_arguments(sub, commands)
    return parser


def _inspect_arguments(sub: Any, commands: Commands) -> None:
    """The ``inspect`` subcommand."""
    p = sub.add_parser('inspect', help='format, span, channels, rates, gaps and warnings of a log')
    p.add_argument(
        'file', help='MCAP file, ROS 1 bag, ROS 2 bag (directory or .db3/.mcap), or CCSDS packets'
    )
    p.add_argument('--json', action='store_true', help='print a JSON object')
    p.add_argument(
        '--layout', metavar='FILE',
        help='packet layout (TOML, or ccsdspy CSV) to read a file of CCSDS space packets',
    )  # fmt: skip
    p.add_argument(
        '--conventions', action='store_true',
        help="each attitude stream's quaternion order and direction, decided from the gyro",
    )  # fmt: skip
    p.set_defaults(func=commands['inspect'])


def _export_arguments(sub: Any, commands: Commands) -> None:
    """The ``export`` subcommand."""
    p = sub.add_parser('export', help='decoded columns of topics to Parquet, CSV or NPZ')
    p.add_argument('file')
    p.add_argument('--topic', action='append', required=True, help='topic to export (repeatable)')
    p.add_argument(
        '--field', action='append', help='dotted field path or member (repeatable; default all)'
    )
    p.add_argument(
        '--format', choices=('parquet', 'csv', 'npz'), default='parquet',
        help='table format (default: parquet)',
    )  # fmt: skip
    p.add_argument(
        '--time-basis', choices=('log', 'publish', 'header'), default='log',
        help='which recorded time indexes the rows: log time, publish time or header.stamp (default: log)',
    )  # fmt: skip
    p.add_argument('--types', action='append', help='.msg/.idl file or directory of definitions')
    p.add_argument(
        '--layout', metavar='FILE',
        help='packet layout (TOML, or ccsdspy CSV) to read a file of CCSDS space packets',
    )  # fmt: skip
    p.add_argument(
        '-o',
        '--output',
        '--out',
        dest='output',
        required=True,
        help='output file (one topic) or directory',
    )
    p.set_defaults(func=commands['export'])


def _convert_arguments(sub: Any, commands: Commands) -> None:
    """The ``convert`` subcommand."""
    p = sub.add_parser(
        'convert', help='a log into MCAP, a ROS 1 bag or a ROS 2 bag; packets and tables into MCAP'
    )
    p.add_argument('file', help='MCAP, ROS 1 bag, ROS 2 bag, CCSDS packets or a parameter table')
    p.add_argument(
        '-o', '--output', '--out', dest='output', required=True,
        help='the new log: .mcap, .bag, or a ROS 2 bag directory (must not exist)',
    )  # fmt: skip
    p.add_argument(
        '--to', choices=('mcap', 'rosbag1', 'rosbag2', 'rosbag2-mcap'), default=None,
        help="the output's format (default: from its name: .mcap, .bag, else a ROS 2 sqlite3 bag)",
    )  # fmt: skip
    p.add_argument('--types', action='append', help='.msg/.idl file or directory of definitions')
    p.add_argument(
        '--layout', metavar='FILE',
        help='packet layout (TOML, or ccsdspy CSV) or table layout ([table]) of the input',
    )  # fmt: skip
    p.set_defaults(func=commands['convert'])


def _reconstruct_arguments(sub: Any, commands: Commands) -> None:
    """The ``reconstruct`` subcommand."""
    p = sub.add_parser(
        'reconstruct', help='attitude over a pass: three-setpoint resolution, or --filter'
    )
    p.add_argument('file', help='the recorded pass')
    p.add_argument(
        '--config', required=True,
        help='mission file (streams, sensors, orbit, [reconstruct]; [filter] with --filter)',
    )  # fmt: skip
    p.add_argument('-o', '--output', '--out', dest='output', required=True, help='output directory')
    p.add_argument(
        '--filter', choices=('ekf', 'ukf'),
        help="filter the mission's [filter] sensors instead of the three-setpoint resolution",
    )  # fmt: skip
    p.add_argument('--smooth', action='store_true', help='RTS smoothing (with --filter ekf)')
    p.set_defaults(func=commands['reconstruct'])


def _plan_arguments(sub: Any, commands: Commands) -> None:
    """The ``plan`` subcommand."""
    p = sub.add_parser(
        'plan', help='rendezvous guidance: impulses of a transfer (RDV-DIR, RDV-IND2)'
    )
    p.add_argument('--config', required=True, help='guidance plan file (TOML or JSON)')
    p.add_argument(
        '-o', '--output', '--out', dest='output', required=True, help='plan with impulses (JSON)'
    )
    p.set_defaults(func=commands['plan'])


def _simulate_arguments(sub: Any, commands: Commands) -> None:
    """The ``simulate`` subcommand."""
    p = sub.add_parser('simulate', help='write a realistic recorded pass with its mission file')
    p.add_argument('scenario', choices=('leo', 'hipparcos', 'rendezvous'))
    p.add_argument(
        '-o',
        '--output',
        '--out',
        dest='output',
        required=True,
        help='the pass (.mcap, .bag or a bag directory)',
    )
    p.add_argument(
        '--format', choices=('mcap', 'rosbag1', 'rosbag2'), default='mcap',
        help='log format (default: mcap)',
    )  # fmt: skip
    p.add_argument(
        '--plant',
        help='anomalies, comma-separated ("" for none): leo bias_step, stuck_mag, star_tracker_dropout, time_jump; hipparcos bias_step, star_tracker_dropout, misexecuted_jet; rendezvous bias_step, star_tracker_dropout, misexecuted_impulse',
    )
    p.add_argument('--duration', type=float, help='pass length, s (default 5400)')
    p.add_argument(
        '--three-setpoint', action='store_true',
        help='leo only: add a side two-axis sun sensor and resolve Earth roll, pitch and the '
        "Sun's azimuth (three geometric setpoints), fed to the filter",
    )  # fmt: skip
    p.add_argument('--seed', type=int, help="random seed (default: the scenario's own)")
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.add_argument(
        '--series', type=int, metavar='N',
        help='leo only: N clean passes into the directory -o, one orbit and mission file, the gyro bias drifting',
    )  # fmt: skip
    p.add_argument(
        '--interval', type=float, default=6 * 3600.0, help='with --series: s between pass starts'
    )
    p.add_argument(
        '--bias-drift',
        default='2e-6,-1e-6,5e-7',
        help='with --series: bias change per pass, rad/s x,y,z',
    )
    p.set_defaults(func=commands['simulate'])


def _replay_arguments(sub: Any, commands: Commands) -> None:
    """The ``replay`` subcommand."""
    p = sub.add_parser('replay', help='filter, smooth, predict, compare and find events in a pass')
    p.add_argument('file', help='the recorded pass')
    p.add_argument('--config', required=True, help='mission file')
    p.add_argument('-o', '--output', '--out', dest='out', required=True, help='output directory')
    p.add_argument('--quiet', action='store_true', help='print nothing but errors')
    p.add_argument('--json', action='store_true', help='print summary.json on stdout')
    p.add_argument(
        '--fail-on',
        choices=('info', 'warning', 'alarm'),
        help='exit with 4 if an event at or above this severity is found',
    )
    p.add_argument(
        '--strict', action='store_true',
        help='exit with 5 if data was lost reading a damaged pass (outputs still written)',
    )  # fmt: skip
    p.add_argument(
        '--profile', action='store_true',
        help="print each step's time and the process's peak memory on stderr (even with --quiet)",
    )  # fmt: skip
    p.set_defaults(func=commands['replay'])


def _draft_mission_arguments(sub: Any, commands: Commands) -> None:
    """The ``draft-mission`` subcommand."""
    p = sub.add_parser(
        'draft-mission',
        help='a mission file for a log, from the log alone (roles, conventions, noise, orbit)',
    )
    p.add_argument('file', help='the recorded pass')
    p.add_argument(
        '-o', '--output', '--out', dest='mission_out', required=True, help='mission file to write'
    )
    p.add_argument('--force', action='store_true', help='replace the mission file if it exists')
    p.add_argument('--quiet', action='store_true', help='print only the file written')
    p.add_argument(
        '--layout', metavar='FILE',
        help='packet layout (TOML, or ccsdspy CSV) or table layout of the log; the draft names it',
    )  # fmt: skip
    p.set_defaults(func=commands['draft-mission'])


def _archive_arguments(sub: Any, commands: Commands) -> None:
    """The ``archive`` subcommand."""
    p = sub.add_parser('archive', help='replay every pass of a directory on Dask, into a catalog')
    p.add_argument('passes', help='directory of passes (MCAP, ROS 1 bags, ROS 2 bag directories)')
    p.add_argument('--config', required=True, help='mission file, for every pass')
    p.add_argument('-o', '--output', '--out', dest='out', required=True, help='catalog directory')
    p.add_argument('--scheduler', help='address of an existing Dask scheduler')
    p.add_argument('--workers', type=int, default=2, help='local worker processes (default 2)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=commands['archive'])


def _serve_arguments(sub: Any, commands: Commands) -> None:
    """The ``serve`` subcommand."""
    p = sub.add_parser(
        'serve', help='play a replay to Foxglove WebSocket clients, with playback control'
    )
    p.add_argument(
        'target', help='a replay directory (replay.mcap, and the pass it names) or an MCAP file'
    )
    p.add_argument('--host', default='127.0.0.1', help='address to bind (default 127.0.0.1)')
    p.add_argument('--port', type=int, default=8765, help='port (default 8765; 0: any free one)')
    p.add_argument('--speed', type=float, default=1.0, help='initial speed, times real time')
    p.add_argument('--loop', action='store_true', help='start again at the end')
    p.add_argument(
        '--play', action='store_true', help='play at once (default: paused at the start)'
    )
    p.add_argument(
        '--backlog', type=int, default=4096,
        help="data frames queued per client at most (default 4096); a slow client loses its oldest first",
    )  # fmt: skip
    p.add_argument('--max-clients', type=int, default=32, help='clients at once (default 32)')
    p.add_argument(
        '--max-buffer-mb', type=int, default=4, help='MiB queued per client at most (default 4)'
    )
    p.add_argument(
        '--http-port', type=int, default=8766,
        help='port of the web console for a replay directory (default 8766; 0: any; -1: none)',
    )  # fmt: skip
    p.set_defaults(func=commands['serve'])


def _trend_arguments(sub: Any, commands: Commands) -> None:
    """The ``trend`` subcommand."""
    p = sub.add_parser('trend', help='quantities across the passes of a catalog, as a page')
    p.add_argument('catalog', help='catalog directory (marmotte archive --out)')
    p.add_argument(
        '-o', '--output', '--out', dest='output', help='the page (default CATALOG/trend.html)'
    )
    p.set_defaults(func=commands['trend'])


def _demo_arguments(sub: Any, commands: Commands) -> None:
    """The ``demo`` subcommand."""
    p = sub.add_parser('demo', help='simulate a LEO pass with a gyro bias step, replay it, report')
    p.add_argument(
        '-o',
        '--output',
        '--out',
        dest='out',
        default='marmotte-demo',
        help='output directory (default: marmotte-demo)',
    )
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.set_defaults(func=commands['demo'])


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version('marmotte')
    except PackageNotFoundError:  # run from a source tree that was never installed
        return 'unknown'


__all__ = ['command_parser']
