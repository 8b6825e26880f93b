"""``fullcar-sim``: the command line without ROS launch files.

Subcommands are thin adapters over plain functions (:mod:`fullcar_sim.app.study`,
:mod:`fullcar_sim.core.batch`, :mod:`fullcar_sim.core.schema`).  Errors in the user's
input print one clear line and exit with status 2; nothing is left
half-written.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..core.schema import SPECS, ParameterError, markdown_table, parse_override
from ..io.bags import BagError


def _add_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--params-file', action='append', default=[], type=Path,
                        metavar='F', help='ROS parameter YAML, applied in order')
    parser.add_argument('-p', dest='overrides', action='append', default=[],
                        metavar='NAME:=VALUE',
                        help='override one parameter, typed as by ros2 run (30 is an '
                             'integer, 30.0 a double)')


def _study(args: argparse.Namespace) -> int:
    from .study import in_process, run_study, through_pipeline
    runner = in_process if args.in_process else through_pipeline(args.output)
    summary = run_study(args.output, runner=runner, base_files=args.params_file,
                        overrides=args.overrides, sweep=not args.no_sweep)
    print(f'wrote {args.output}/summary.json, summary.md and plots/ '
          f'({len(summary)} cases)')
    print((args.output / 'summary.md').read_text())
    return 0


def _run(args: argparse.Namespace) -> int:
    from ..io.files import ProgressBar
    from .runner import PipelineError, run_pipeline
    from ..core.schema import resolve
    extra = {} if args.duration is None else {'duration': args.duration}
    if args.foxglove is not None:
        extra.update(foxglove_port=args.foxglove, foxglove_host=args.foxglove_host)
    params = resolve(args.params_file, args.overrides, extra)
    if args.foxglove is not None:
        print(f'Foxglove: open ws://{args.foxglove_host}:{args.foxglove} in the Foxglove app')
    try:
        result = run_pipeline(params, args.output, progress=ProgressBar('pipeline'),
                              record=args.record, namespace=args.namespace, view=args.view,
                              controller=args.controller)
    except PipelineError as error:
        print(f'fullcar-sim: {error}', file=sys.stderr)
        return 1
    print(f'wrote {args.output}/metrics.json ({result["samples"]} samples, '
          f'{"complete" if result["complete"] else "INCOMPLETE"})')
    for name, value in result['metrics'].items():
        print(f'  {name:28s} {value!r:>24} {result["units"].get(name, "")}')
    return 0


def _record(args: argparse.Namespace) -> int:
    from ..nodes.recorder import main as recorder_main
    ros_args = ['--ros-args', '-p', f'bag_path:={args.bag}', '-p', f'storage:={args.storage}']
    for path in args.params_file:
        ros_args += ['--params-file', str(path)]
    for text in args.overrides:
        ros_args += ['-p', text]
    if args.topics:
        ros_args += ['-p', f'topics:={args.topics}']
    return recorder_main(['recorder', *ros_args])


def _analyze(args: argparse.Namespace) -> int:
    from ..io.bags import analyze_bag
    metrics = analyze_bag(args.bag, args.output, args.params_file, args.overrides,
                          args.namespace)
    print(f'wrote {args.output}/metrics.json, metrics.csv, samples.npz and plots/')
    for name, value in metrics.items():
        print(f'  {name:28s} {value!r:>24}')
    return 0


def _compare(args: argparse.Namespace) -> int:
    from ..io.bags import compare_bags
    print(compare_bags(args.bag_a, args.bag_b, args.output, args.overrides, args.namespace))
    print(f'wrote {args.output}/compare.md and plots/')
    return 0


def sweep_values(tokens: Sequence[str]) -> list:
    """The values of ``fullcar-sim sweep``: each typed as by ``-p`` (``30.0`` a
    double, ``30`` an integer), or ``START:STOP:COUNT`` for evenly spaced doubles."""
    values: list = []
    for token in tokens:
        if re.fullmatch(r'[-+.\deE]+:[-+.\deE]+:\d+', token):
            start, stop, count = token.split(':')
            values += [float(v) for v in np.linspace(float(start), float(stop), int(count))]
        else:
            values.append(parse_override(f'value:={token}')[1])
    if not values:
        raise ParameterError(['a sweep needs at least one value'])
    return values


def _sweep(args: argparse.Namespace) -> int:
    from ..io.files import ProgressBar, atomic_write_csv, atomic_write_json
    from ..core.schema import resolve
    from .study import parameter_sweep, plot_sweep, road_title
    base = resolve(args.params_file, args.overrides)
    table = parameter_sweep(base, args.name, sweep_values(args.values),
                            progress=ProgressBar(f'sweep of {args.name}'))
    atomic_write_json(args.output / 'sweep.json', table)
    atomic_write_csv(args.output / 'sweep.csv', list(table), zip(*table.values()))
    plot_sweep({'': table}, args.output / 'sweep.png', road_title(base), name=args.name)
    print(f'wrote {args.output}/sweep.json, sweep.csv and sweep.png')
    for metric in ('rms_body_accel_wk', 'rms_dyn_tire_load_front', 'wheel_off_ground_fraction'):
        print(f'  {metric:28s} ' + ' '.join(f'{v:.4g}' for v in table[metric]))
    return 0


def _params(args: argparse.Namespace) -> int:
    print(markdown_table())
    return 0


def _modes(args: argparse.Namespace) -> int:
    from ..core.modes import modes, modes_table
    from ..core.schema import resolve
    print(modes_table(modes(resolve(args.params_file, args.overrides)), shown=args.shares))
    return 0


def _mount_tuning(args: argparse.Namespace) -> int:
    from ..core.model import den_hartog_mount
    from ..core.schema import resolve
    params = resolve(args.params_file, args.overrides)
    if float(params['motor_mass']) <= 0.0:
        raise ParameterError([f"motor_mass={params['motor_mass']!r}: there is no motor to "
                              'mount; allowed: (0, 200] kg, e.g. -p motor_mass:=30.0'])
    tuned = den_hartog_mount(params)
    # A ROS parameter file: `fullcar-sim mount-tuning ... > tuned.yaml` is one
    # more --params-file.
    print(f"# Den Hartog's tuning for a {float(params['motor_mass']):g} kg motor on "
          f"{params['motor_axles']} axles\n# (it minimises the wheel's displacement "
          'response, not the dynamic tire load)\n/**:\n  ros__parameters:')
    print(f"    motor_mass: {float(params['motor_mass'])!r}  # [kg]")
    print(f"    motor_axles: '{params['motor_axles']}'")
    print("    motor_mount: 'dynamic_damper'")
    for name, value in tuned.items():
        print(f'    {name}: {value:.1f}  # [{SPECS[name].unit}]')
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fullcar-sim``."""
    parser = argparse.ArgumentParser(prog='fullcar-sim', description=__doc__.split('\n')[0])
    commands = parser.add_subparsers(dest='command', required=True)
    study = commands.add_parser('study', help='standard vs in-wheel-motor comparison')
    _add_params(study)
    study.add_argument('--output', type=Path, default=Path('results'),
                       help='directory for summary.json, summary.md and plots (default: '
                            'results)')
    study.add_argument('--no-sweep', action='store_true', help='skip the motor-mass sweep')
    study.add_argument('--in-process', action='store_true',
                       help='run the core in this process instead of the three ROS nodes '
                            '(same numbers, faster start)')
    study.set_defaults(handler=_study)
    run = commands.add_parser('run', help='run the three ROS nodes as processes')
    _add_params(run)
    run.add_argument('--duration', type=float, help='sim time to run (s)')
    run.add_argument('--output', type=Path, default=Path('results/run'),
                     help='directory for metrics.json, metrics.csv, samples.npz and logs')
    run.add_argument('--record', type=Path, metavar='DIR',
                     help='also record the run into a rosbag2 bag at DIR (must not exist)')
    run.add_argument('--namespace', metavar='NS',
                     help='run the car in namespace NS (e.g. /car2), beside other cars')
    run.add_argument('--controller', metavar='EXE',
                     help='start EXE as the suspension controller, in lockstep '
                          '(suspension_control:=external), e.g. suspension_controller')
    run.add_argument('--view', action='store_true',
                     help='start the visualizer: visualization/markers (and /tf) for RViz')
    run.add_argument('--foxglove', type=int, nargs='?', const=8765, metavar='PORT',
                     help='serve the outputs and a 3D scene to the Foxglove app on PORT '
                          '(default 8765); implies --view')
    run.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                     help='address the Foxglove server binds to (default 127.0.0.1)')
    run.set_defaults(handler=_run)
    record = commands.add_parser('record', help='record the contract topics into a bag')
    _add_params(record)
    record.add_argument('bag', type=Path, help='bag directory to create (must not exist)')
    record.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    record.add_argument('--topics', default='', help='comma-separated topics (default: all)')
    record.set_defaults(handler=_record)
    analyze = commands.add_parser('analyze', help='metrics and plots of a recorded bag')
    _add_params(analyze)
    analyze.add_argument('bag', type=Path)
    analyze.add_argument('--namespace', metavar='NS',
                         help='the car to read (e.g. /car2); needed when the bag holds several')
    analyze.add_argument('--output', type=Path, default=Path('results/analyze'))
    analyze.set_defaults(handler=_analyze)
    compare = commands.add_parser('compare', help='%% change table and plots of two bags')
    _add_params(compare)
    compare.add_argument('bag_a', type=Path)
    compare.add_argument('bag_b', type=Path)
    compare.add_argument('--namespace', metavar='NS',
                         help='the car to read in both bags (e.g. /car2)')
    compare.add_argument('--output', type=Path, default=Path('results/compare'))
    compare.set_defaults(handler=_compare)
    sweep = commands.add_parser('sweep', help='metrics against one parameter, in one batch run '
                                              '(no ROS needed)')
    _add_params(sweep)
    sweep.add_argument('name', help='the parameter to sweep, e.g. motor_mass')
    sweep.add_argument('values', nargs='+', metavar='VALUE',
                       help='values typed as by -p (30.0 a double), or START:STOP:COUNT')
    sweep.add_argument('--output', type=Path, default=Path('results/sweep'),
                       help='directory for sweep.json, sweep.csv and sweep.png')
    sweep.set_defaults(handler=_sweep)
    params = commands.add_parser('params', help='print the parameter table')
    params.set_defaults(handler=_params)
    modes = commands.add_parser('modes', help="the linear model's modes: frequency, damping "
                                              'ratio and energy shares (no ROS needed)')
    _add_params(modes)
    modes.add_argument('--shares', type=int, default=3, metavar='N',
                       help='how many energy shares to show per mode (default 3)')
    modes.set_defaults(handler=_modes)
    tuning = commands.add_parser('mount-tuning', help="Den Hartog's motor-mount tuning for "
                                                      'a configuration, as YAML lines')
    _add_params(tuning)
    tuning.set_defaults(handler=_mount_tuning)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``fullcar-sim``."""
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except (ParameterError, BagError, ValueError, FileNotFoundError) as error:
        print(f'fullcar-sim: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('fullcar-sim: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
