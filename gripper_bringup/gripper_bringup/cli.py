"""The ``gripper`` command: bring the suite up and drive it from a terminal.

Conveniences over the same topics and services that ``ros2 service call`` and
``ros2 topic echo`` use (see README). Exit codes: 0 done, 1 refused by the suite (its message
is printed), 2 bad argument, 3 no suite running (nothing answered within --timeout).
"""
from __future__ import annotations

import argparse
import math
import sys

from gripper_common.stop_signals import terminate_as_interrupt
from gripper_common.transport import use_suite_transport
from gripper_control.slip_reflex import REFLEX_OFF, REFLEX_ON, REFLEX_PARAMETER

EXIT_REFUSED, EXIT_USAGE, EXIT_NO_SUITE = 1, 2, 3
LEVELS = {'low': 1, 'medium': 2, 'high': 3}
# SetForce.srv slip_reflex: as the controller's parameter, on, off.
SLIP_REFLEX = {'parameter': REFLEX_PARAMETER, 'on': REFLEX_ON, 'off': REFLEX_OFF}


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='gripper', description=__doc__.splitlines()[0])
    parser.add_argument('--namespace', '-n', default='/gripper',
                        help='namespace of the suite (default /gripper)')
    parser.add_argument('--timeout', type=finite_float, default=5.0,
                        help='seconds to wait for the suite to answer (default 5)')
    commands = parser.add_subparsers(dest='command', required=True)
    up = commands.add_parser('up', help='start the suite as supervised processes')
    up.add_argument('--backend', choices=['virtual', 'sim', 'serial'], default='virtual',
                    help='virtual: virtual_device on a pty + serial driver (default); sim: the '
                         'driver\'s in-process simulator; serial: real hardware on --port')
    up.add_argument('--port', help='serial device for --backend serial')
    up.add_argument('--params', help='ROS params YAML for all nodes')
    up.add_argument('--scenario', default='centred', help='simulated object (default centred)')
    up.add_argument('--rate-hz', type=finite_float, help='sensor rate (default 500)')
    up.add_argument('--plant-unit', type=int, default=-1,
                    help='virtual backend: a simulated unit whose motor, friction and backlash '
                         'differ from the description, drawn from this number (try gripper '
                         'identify on it)')
    up.add_argument('--composed', action='store_true',
                    help='driver, estimator and controller as nodes of one process (fewer '
                         'cores; a crash of one ends all three)')
    opening = commands.add_parser('set-opening', help='move to an opening (m)')
    opening.add_argument('opening', type=finite_float)
    force = commands.add_parser('set-force', help='close and hold a force (N) or a level')
    force.add_argument('force', type=finite_float, nargs='?')
    force.add_argument('--level', choices=sorted(LEVELS))
    force.add_argument('--width', type=finite_float, help='expected object width (m)')
    force.add_argument('--slip-reflex', choices=list(SLIP_REFLEX), default='parameter',
                       help='grip harder while the estimator reports slip (default: as the '
                            "controller's slip_reflex.enabled)")
    commands.add_parser('stop', help='stop moving and hold')
    identify = commands.add_parser(
        'identify', help="identify this unit's c1, c2, friction and backlash from a short "
        'excitation (fingers free, about 6 mm of travel from where they are), then check the '
        "potentiometer at both end stops (drives fully closed and open; ~25 s)")
    identify.add_argument('--out', help='params file to write: the identified c1, c2 and the '
                          'potentiometer line checked at the end stops')
    identify.add_argument('--blocked', action='store_true',
                          help='instead, identify the blocked force per volt (the force '
                          "regulator's gain) on the rigid object the fingers hold now "
                          '(3-15 N): a slow closing ramp that raises the force by 20 N and '
                          'leaves it held; ~5 s')
    identify.add_argument('--wait', type=finite_float, default=60.0,
                          help='longest wait for the result, s (default 60)')
    commands.add_parser('tare', help='zero the strain gauges when the evidence says the '
                        'fingers are free (refused in contact or with no evidence)')
    commands.add_parser('tare-free', help='zero the strain gauges on your word that nothing '
                        'touches the fingers')
    echo = commands.add_parser('echo', help='print a topic')
    echo.add_argument('topic', choices=['contact', 'state', 'sensors'])
    echo.add_argument('--count', type=int, default=0, help='stop after N messages')
    echo.add_argument('--every', type=int, default=1, help='print one message in N')
    commands.add_parser('status', help='which nodes are alive; mode, opening, force, faults')
    demo = commands.add_parser('demo', help='bring the suite up on the virtual device and run a '
                               'scripted grasping session')
    demo.add_argument('--figure', default='out/demo.png', help='figure of the run (PNG)')
    calibrate = commands.add_parser(
        'calibrate', help='fit the gauges\' sensitivity to a bench recording with known loads '
        '(no suite needed); writes the estimator\'s calibration_file')
    calibrate.add_argument('recording', help='.npz: forces_n, locations_m, strains, noise_strain')
    calibrate.add_argument('--out', required=True, help='calibration file to write (.npz)')
    record = commands.add_parser('record', help='record the suite\'s topics to MCAP')
    record.add_argument('file')
    record.add_argument('--duration', type=finite_float, default=0.0,
                        help='seconds (0: until Ctrl-C)')
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    use_suite_transport()   # for this process and the suite it brings up
    if args.command == 'up':
        from gripper_bringup.process_group import SuiteOptions, run_suite
        options = SuiteOptions(backend=args.backend, port=args.port, namespace=args.namespace,
                               params_file=args.params, scenario=args.scenario,
                               rate_hz=args.rate_hz, composed=args.composed,
                               plant_unit=args.plant_unit)
        if args.backend == 'serial' and not args.port:
            parser.error('--backend serial needs --port DEV')
        sys.exit(run_suite(options))
    if args.command == 'demo':
        import pathlib

        from gripper_bringup.demo import run_demo
        sys.exit(run_demo(pathlib.Path(args.figure)))
    if args.command == 'calibrate':
        sys.exit(run_calibrate(args.recording, args.out))
    if args.command == 'set-force' and (args.force is None) == (args.level is None):
        parser.error('give a force in N or --level low|medium|high (one of them)')
    from gripper_bringup.cli_client import SuiteClient, SuiteNotRunning
    # SIGTERM stops a command as Ctrl-C does (exit 0); `record` handles both itself.
    terminate_as_interrupt()
    try:
        with SuiteClient(args.namespace, args.timeout) as client:
            sys.exit(run_command(client, args))
    except SuiteNotRunning as error:
        print(f'gripper: {error}', file=sys.stderr)
        sys.exit(EXIT_NO_SUITE)
    except KeyboardInterrupt:
        sys.exit(0)


def run_calibrate(recording: str, out: str) -> int:
    """``gripper calibrate``: ROS-free, on files (exit 1 with the reason when refused)."""
    from gripper_description.description import GripperDescription
    from gripper_estimation.gauge_calibration import calibrate_recording
    try:
        print(calibrate_recording(recording, out, GripperDescription.default().beam))
    except ValueError as error:      # CalibrationRefused is one
        print(f'calibration refused: {error}', file=sys.stderr)
        return EXIT_REFUSED
    return 0


def run_command(client, args) -> int:
    if args.command == 'set-opening':
        return report(client.set_opening(args.opening))
    if args.command == 'set-force':
        level = LEVELS[args.level] if args.level else 0
        return report(client.set_force(args.force or 0.0, level, args.width or 0.0,
                                       SLIP_REFLEX[args.slip_reflex]))
    if args.command == 'stop':
        return report(client.trigger('stop'))
    if args.command == 'identify':
        from gripper_bringup.identify_command import run_identify
        return run_identify(client, args.out, args.wait, args.blocked)
    if args.command in ('tare', 'tare-free'):
        return report(client.trigger(args.command.replace('-', '_')))
    if args.command == 'echo':
        client.echo(args.topic, args.count, max(1, args.every), print)
        return 0
    if args.command == 'status':
        print(client.status_text())
        return 0
    if args.command == 'record':
        from gripper_bringup.recorder import record
        return record(client, args.file, args.duration)
    raise AssertionError(args.command)


def report(reply: tuple[bool, str]) -> int:
    success, message = reply
    if success:
        print(message)
    else:
        print(message if message.startswith('refused') else f'refused: {message}',
              file=sys.stderr)
    return 0 if success else EXIT_REFUSED
