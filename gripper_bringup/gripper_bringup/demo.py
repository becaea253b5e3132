"""``gripper demo`` (``make demo``): the whole suite on the virtual device, a scripted session.

The suite runs as separate processes (virtual_device on a pty, the serial driver, the
estimator, the controller) in its own namespace. The script then, as a user would over the
suite's services and topics:

1. opens to 6 cm (time-optimal move; the time is compared with T* of SPEC §4);
2. closes on the bolted 3 cm object at MEDIUM force, with its width known (the report:
   object dimensions are known), and prints the contact estimate and the grasp verdict;
3. releases, replaces the object with one touching near the faces' upper edge (an off-centre
   grasp on the finger faces), grasps again and shows the IMPROPER verdict;
4. releases, prints a summary of the measured figures and writes a figure of the run.

Exit code 0 when every step did what it should, 1 with the reason otherwise.
"""
from __future__ import annotations

import math
import os
import pathlib
import signal
import socket
import tempfile
import time
from dataclasses import dataclass, field

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions

from gripper_bringup.cli_client import enum_name
from gripper_bringup.process_group import ProcessGroup, SuiteOptions, suite_processes
from gripper_common.services import ServiceUnavailable, call_service
from gripper_common.stop_signals import terminate_as_interrupt
from gripper_control.modes import Mode
from gripper_control.time_optimal import minimum_time_s
from gripper_description.description import GripperDescription
from gripper_estimation.grasp import GraspClass
from gripper_msgs.msg import ContactEstimate, GripperState, SensorReadings
from gripper_msgs.srv import SetForce, SetOpening

NAMESPACE = '/demo_gripper'


class DemoFailed(RuntimeError):
    pass


@dataclass
class Recording:
    """What the demo saw, for the summary and the figure."""

    t0: float = field(default_factory=time.monotonic)
    sensors: list[tuple[float, float, float]] = field(default_factory=list)
    states: list[tuple[float, int, float]] = field(default_factory=list)
    contacts: list[tuple[float, float, int]] = field(default_factory=list)
    marks: list[tuple[float, str]] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)


class DemoSession:
    """The demo's ROS client: service calls and waits on the suite's topics."""

    def __init__(self, recording: Recording, log) -> None:
        self.node = Node('gripper_demo', namespace=NAMESPACE)
        self.recording = recording
        self.log = log
        self.state: GripperState | None = None
        self.contact: ContactEstimate | None = None
        self.node.create_subscription(GripperState, 'state', self._on_state, QoSProfile(depth=10))
        self.node.create_subscription(ContactEstimate, 'contact', self._on_contact,
                                      QoSProfile(depth=10))
        self.node.create_subscription(SensorReadings, 'sensors', self._on_sensors,
                                      qos_profile_sensor_data)

    def _now(self) -> float:
        return time.monotonic() - self.recording.t0

    def _on_state(self, message: GripperState) -> None:
        self.state = message
        self.recording.states.append((self._now(), message.mode, message.holding_force))

    def _on_contact(self, message: ContactEstimate) -> None:
        self.contact = message
        if message.valid:
            self.recording.contacts.append((self._now(), message.holding_force, message.grasp))

    def _on_sensors(self, message: SensorReadings) -> None:
        self.recording.sensors.append((self._now(), message.opening, message.armature_voltage))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def wait_for(self, predicate, timeout_s: float, what: str):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.02)
            value = predicate()
            if value:
                return value
        detail = f' (controller: {enum_name(Mode, self.state.mode)}, {self.state.detail})' \
            if self.state else ''
        raise DemoFailed(f'timed out after {timeout_s:g} s waiting for {what}{detail}')

    def call(self, service_type, name: str, request):
        try:
            reply = call_service(self.node, service_type, name, request, timeout_s=20.0)
        except ServiceUnavailable as error:
            raise DemoFailed(f'{NAMESPACE}/{error}') from None
        if not reply.success:
            raise DemoFailed(f'{name} refused: {reply.message}')
        return reply

    def move(self, opening_m: float) -> float:
        """set_opening and wait until there; returns the time taken (s)."""
        self.recording.marks.append((self._now(), f'open {opening_m * 100:.1f} cm'))
        start = time.monotonic()
        self.call(SetOpening, 'set_opening', SetOpening.Request(opening=opening_m))
        self.wait_for(lambda: self.state is not None and
                      self.state.mode == GripperState.POSITIONING, 5.0, 'the move to start')
        self.wait_for(lambda: self.state.at_target or self.state.mode != GripperState.POSITIONING,
                      20.0, f'the move to {opening_m * 100:.1f} cm')
        if not self.state.at_target:
            raise DemoFailed(f'move to {opening_m} m ended in {enum_name(Mode, self.state.mode)}: '
                             f'{self.state.detail}')
        return time.monotonic() - start

    def grasp(self, level: int, width_m: float) -> tuple[float, ContactEstimate]:
        """set_force at a level with the object's width; wait for HOLDING and a settled
        contact estimate. Returns (time to HOLDING, the contact estimate)."""
        self.recording.marks.append((self._now(), 'grasp'))
        start = time.monotonic()
        self.call(SetForce, 'set_force', SetForce.Request(level=level, expected_width=width_m))
        self.wait_for(lambda: self.state.mode == GripperState.HOLDING, 40.0, 'the grasp to hold')
        took = time.monotonic() - start
        self.spin_for(1.0)   # the estimator's location window settles on the held grasp
        contact = self.wait_for(lambda: self.contact if self.contact is not None and
                                self.contact.valid else None, 5.0, 'a valid contact estimate')
        return took, contact


def _control(path: str, command: str) -> str:
    """One command to the virtual device's fault-injection socket."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as sock:
        reply_path = tempfile.mktemp(prefix='gripper-demo-')
        sock.bind(reply_path)
        sock.settimeout(5.0)
        try:
            sock.sendto(command.encode(), path)
            return sock.recv(4096).decode()
        finally:
            os.unlink(reply_path)


def _describe(contact: ContactEstimate) -> str:
    lines = [f'    verdict: {enum_name(GraspClass, contact.grasp)} - {contact.grasp_detail}',
             f'    holding force {contact.holding_force:.2f} +/- '
             f'{contact.holding_force_stddev:.2f} N (method {contact.method})']
    for index, finger in enumerate(contact.fingers):
        where = (f'at ({finger.location.x * 1e3:+.1f}, {finger.location.y * 1e3:+.1f}) mm from '
                 'the face centre' if finger.location_valid else 'location not determined')
        lines.append(f'    finger {index + 1}: {"contact" if finger.in_contact else "free"}, '
                     f'F = ({finger.force.x:+.2f}, {finger.force.y:+.2f}, {finger.force.z:+.2f}) '
                     f'N, {where}')
    return '\n'.join(lines)


def write_figure(recording: Recording, path: pathlib.Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    if recording.sensors:
        t, opening, voltage = zip(*recording.sensors, strict=True)
        axes[0].plot(t, [o * 1e3 for o in opening])
        axes[1].plot(t, voltage)
    if recording.contacts:
        t, force, _ = zip(*recording.contacts, strict=True)
        axes[2].plot(t, force, label='estimator holding force')
    if recording.states:
        t, _, force = zip(*recording.states, strict=True)
        axes[2].plot(t, force, '--', label='controller (eq. 4.45)')
    for ax, label in zip(axes, ('opening [mm]', 'armature voltage [V]', 'holding force [N]'),
                         strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        for time_s, text in recording.marks:
            ax.axvline(time_s, color='grey', lw=0.5)
            if ax is axes[0]:
                ax.text(time_s, ax.get_ylim()[1], text, fontsize=7, va='top')
    axes[2].legend(loc='upper left')
    axes[2].set_xlabel('time [s]')
    figure.suptitle('gripper demo: virtual device + serial driver + estimator + controller')
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_demo(figure_path: pathlib.Path, log=print) -> int:
    description = GripperDescription.default()
    workdir = tempfile.mkdtemp(prefix='gripper-demo-')
    options = SuiteOptions(backend='virtual', namespace=NAMESPACE, scenario='centred')
    processes = ProcessGroup(suite_processes(options, workdir), log=log, log_dir=workdir)
    recording = Recording()
    summary: list[str] = []
    # Ctrl-C and SIGTERM interrupt the session (KeyboardInterrupt, below), not rclpy's
    # context under a spin (gripper_common.stop_signals).
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    previous_sigterm = terminate_as_interrupt()
    try:
        log(f'[demo] starting the suite in {NAMESPACE} (logs in {workdir})')
        processes.start_all()
        session = DemoSession(recording, log)
        session.wait_for(lambda: session.state is not None and math.isfinite(session.state.opening)
                         and session.state.mode == GripperState.IDLE, 30.0, 'the suite to be up')
        start = session.state.opening
        log(f'[demo] suite up; opening {start * 100:.2f} cm')

        took = session.move(0.06)
        t_star = minimum_time_s(abs(start - 0.06), description)
        log(f'[demo] 1. opened to 6 cm in {took:.2f} s (T* = {t_star:.2f} s for the '
            f'{abs(start - 0.06) * 1e3:.1f} mm move, incl. service and topic latency)')
        summary.append(f'open {start * 100:.2f} -> 6.00 cm: {took:.2f} s, T* {t_star:.2f} s, '
                       f'final {session.state.opening * 100:.3f} cm')

        target = SetForce.Request.MEDIUM
        took, contact = session.grasp(target, 0.03)
        log(f'[demo] 2. grasped the 3 cm object at MEDIUM in {took:.2f} s; contact estimate:')
        log(_describe(contact))
        if contact.grasp != ContactEstimate.PROPER:
            raise DemoFailed(f'expected a PROPER grasp, the estimator says '
                             f'{enum_name(GraspClass, contact.grasp)}: {contact.grasp_detail}')
        summary.append(f'grasp MEDIUM (12 N): controller {session.state.holding_force:.2f} N, '
                       f'estimator {contact.holding_force:.2f} N, verdict PROPER, '
                       f'{took:.2f} s to HOLDING')

        session.move(0.05)
        log('[demo] 3. released; now an object touching near the faces\' upper edge')
        reply = _control(os.path.join(workdir, 'gripper_control.sock'), 'scenario edge_contact')
        if not reply.startswith('ok'):
            raise DemoFailed(f'the virtual device refused the scenario change: {reply}')
        took, contact = session.grasp(target, 0.03)
        log(_describe(contact))
        if contact.grasp != ContactEstimate.IMPROPER:
            raise DemoFailed(f'expected an IMPROPER grasp, the estimator says '
                             f'{enum_name(GraspClass, contact.grasp)}: {contact.grasp_detail}')
        summary.append(f'off-centre grasp: verdict IMPROPER ({contact.grasp_detail})')

        session.move(0.06)
        log('[demo] 4. released')
        write_figure(recording, figure_path)
        log('\n[demo] summary (measured in this run):')
        for line in summary:
            log(f'  - {line}')
        log(f'  - figure: {figure_path}')
        log('[demo] all steps succeeded')
        return 0
    except DemoFailed as error:
        log(f'[demo] FAILED: {error}')
        write_figure(recording, figure_path)
        return 1
    except KeyboardInterrupt:
        log('[demo] interrupted; stopping the suite')
        return 0
    finally:
        rclpy.try_shutdown()
        processes.stop_all()
        signal.signal(signal.SIGTERM, previous_sigterm)
