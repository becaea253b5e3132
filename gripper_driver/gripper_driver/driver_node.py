"""Node ``gripper_driver`` (executable ``driver``): the only path to the motor.

A managed (lifecycle) node that configures and activates itself when ``autostart`` is true.
Configure loads the backend and creates the publishers and the command subscription; activate
opens the backend and starts the loop at ``rate_hz``; deactivate and shutdown zero the voltage;
cleanup, and shutdown from a configured state, close the backend and destroy what configure
created. Each loop cycle:

1. take the backend's new samples, calibrate them (eqs 5.47, 5.48) and check them for faults;
2. compute the voltage to apply from the latest command through the CommandGuard (clamp,
   slew, watchdog, end stops, zero on fault) and send it;
3. publish ``sensors`` (one message per sample, stamped at sampling) and, in sim mode,
   ``sim/ground_truth``. (``joint_states`` comes from the estimator, which knows the force.)

``/diagnostics`` reports the achieved rate, faults, the link and the guard's counters.
"""
from __future__ import annotations

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time

from gripper_common.diagnostics import publish_status
from gripper_common.node_runner import run_node
from gripper_common.parameters import DeclaredParameters, ParameterError
from gripper_common.qos import COMMAND_QOS
from gripper_common.rates import RateWindow
from gripper_common.stamps import stamp_s
from gripper_description.description import ParameterSpec
from gripper_driver.backend import Backend, BackendError, TruthSnapshot, load_backend_class
from gripper_driver.calibration import (
    CalibratedSample,
    Calibration,
    RateEstimator,
)
from gripper_driver.fault_monitor import FaultConfig, SensorFaultMonitor
from gripper_driver.safety import CommandGuard, GuardConfig
from gripper_msgs.msg import ArmatureCommand, SensorReadings, SimGroundTruth

NODE_PARAMETERS = [
    ParameterSpec('autostart', True, 'configure and activate at start-up'),
    ParameterSpec('backend', 'sim', 'backend: sim (built-in simulator), serial, or another '
                  'registered in the gripper_driver.backends entry points'),
    ParameterSpec('rate_hz', 500.0, 'loop, sampling and publish rate, Hz', 10.0, 2000.0),
    ParameterSpec('command_timeout_s', 0.2, 'zero the voltage when no command has arrived '
                  'for this long, s', 0.005, 10.0),
    ParameterSpec('slew_rate_v_per_s', 6000.0, 'largest change of the applied voltage, V/s',
                  1.0, 1.0e6),
    ParameterSpec('end_stop_margin_m', 2.0e-4, 'refuse to drive further into an end stop '
                  'closer than this, m', 0.0, 0.01),
    ParameterSpec('stale_timeout_s', 0.2, 'fault when no sample arrives for this long, s',
                  0.005, 10.0),
    ParameterSpec('frozen_samples', 50, 'fault when this many identical samples arrive', 3,
                  100000),
    ParameterSpec('fault_recovery_s', 0.5, 'a fault clears when its cause is gone this long, s',
                  0.0, 60.0),
    ParameterSpec('rate_filter_time_constant_s', 0.02, 'low-pass of the opening rate, s', 0.0,
                  1.0),
    ParameterSpec('strain_offsets', [0.0] * 8, 'per-gauge strain offsets subtracted after '
                  'eq. 5.48 (gauges 1-8, dimensionless)', -0.01, 0.01),
    ParameterSpec('strain_gains', [1.0] * 8, 'per-gauge gain corrections (gauges 1-8)', 0.5,
                  2.0),
    ParameterSpec('frame_id', 'gripper', 'frame of the stamped messages'),
    ParameterSpec('diagnostics_period_s', 1.0, 'period of /diagnostics, s', 0.1, 60.0),
    ParameterSpec('ground_truth_rate_hz', 100.0, 'rate of sim/ground_truth (backends with a '
                  'ground truth), Hz', 1.0, 2000.0),
]
# A command stamped more than this before its arrival (or after it) is timed from its arrival:
# its stamp is from another clock.
STAMP_PLAUSIBLE_AGE_S = 1.0


class DriverNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__('gripper_driver')
        self.parameters = DeclaredParameters(self, NODE_PARAMETERS)
        self.backend: Backend | None = None
        self._backend_class = self._declare_backend()
        self._timer = None
        self._last_sample: CalibratedSample | None = None
        self._last_rate = 0.0
        self._samples_published = 0
        self._commands_refused = 0
        self._rates = RateWindow('samples')
        self._max_period_s = 0.0
        self._last_tick_s: float | None = None
        self._next_truth_s = 0.0
        # When the last accepted command was issued (what its timeout counts from), published
        # with every sample; zero before the first.
        self._command_stamp = Time().to_msg()
        # Created by on_configure, destroyed by on_cleanup (None while unconfigured).
        self.sensors_pub = self.truth_pub = self.command_sub = None
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(self.parameters['diagnostics_period_s'], self._publish_diagnostics)
        if self.parameters['autostart']:
            self.trigger_configure()
            if self._state_label() == 'inactive':
                self.trigger_activate()

    def _declare_backend(self) -> type[Backend]:
        name = self.parameters['backend']
        try:
            backend_class = load_backend_class(name)
        except BackendError as error:
            raise ParameterError(f'backend: {error}') from error
        self.backend_parameters = DeclaredParameters(self, backend_class.PARAMETERS,
                                                     include_description=False)
        return backend_class

    def _state_label(self) -> str:
        return self._state_machine.current_state[1]

    # lifecycle -------------------------------------------------------------------------
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        p = self.parameters
        description = p.description()
        try:
            self.calibration = Calibration(description.potentiometer, description.bridge,
                                           p['strain_offsets'], p['strain_gains'])
            self.guard = CommandGuard(GuardConfig(
                max_voltage_v=description.motor.max_voltage_v,
                slew_rate_v_per_s=p['slew_rate_v_per_s'],
                command_timeout_s=p['command_timeout_s'],
                min_opening_m=description.stroke.min_opening_m,
                max_opening_m=description.stroke.max_opening_m,
                end_stop_margin_m=p['end_stop_margin_m']))
        except ValueError as error:
            self.get_logger().error(f'configure failed: {error}')
            return TransitionCallbackReturn.FAILURE
        code_min, code_max = description.bridge.code_limits()
        self.monitor = SensorFaultMonitor(FaultConfig(
            stale_timeout_s=p['stale_timeout_s'], frozen_samples=p['frozen_samples'],
            recovery_s=p['fault_recovery_s'], counts_max=description.potentiometer.counts_max,
            strain_code_min=code_min, strain_code_max=code_max))
        self.rate_estimator = RateEstimator(p['rate_filter_time_constant_s'])
        self.backend = self._backend_class(description, p['rate_hz'],
                                           dict(self.backend_parameters.values))
        self.sensors_pub = self.create_lifecycle_publisher(
            SensorReadings, 'sensors', qos_profile_sensor_data)
        self.truth_pub = self.create_lifecycle_publisher(
            SimGroundTruth, 'sim/ground_truth', qos_profile_sensor_data) \
            if self.backend.HAS_GROUND_TRUTH else None
        self._face_centre_y_m = description.beam.face_centre_y_m
        self.command_sub = self.create_subscription(
            ArmatureCommand, 'cmd/armature_voltage', self._on_command, COMMAND_QOS)
        self.get_logger().info(f'configured with backend {self.parameters["backend"]}')
        return super().on_configure(state)

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        try:
            self.backend.open()
        except BackendError as error:
            self.get_logger().error(str(error))
            return TransitionCallbackReturn.FAILURE
        self.guard.zero()
        self._timer = self.create_timer(1.0 / self.parameters['rate_hz'], self._tick)
        self.get_logger().info(f'active at {self.parameters["rate_hz"]} Hz')
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self._stop_motion()
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        self._release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        # From inactive or active this is a cleanup too; from unconfigured there is nothing.
        self._release()
        return super().on_shutdown(state)

    def _stop_motion(self) -> None:
        # The zero goes out first: nothing that can fail on the ROS side (a timer destroyed
        # on a context being torn down) may come between a stop and 0 V at the motor.
        if self.backend is not None:
            self.guard.zero()
            self.backend.apply_voltage(0.0)
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def _release(self) -> None:
        """Undo on_configure (after stopping what on_activate started): close the backend
        (its last command is 0 V) and destroy the publishers and the subscription, so that a
        new configure starts afresh. Does nothing a second time."""
        try:
            self._stop_motion()
        finally:
            if self.backend is not None:
                self.backend.close()
                self.backend = None
        for publisher in (self.sensors_pub, self.truth_pub):
            if publisher is not None:
                self.destroy_lifecycle_publisher(publisher)
        if self.command_sub is not None:
            self.destroy_subscription(self.command_sub)
        self.sensors_pub = self.truth_pub = self.command_sub = None
        self._last_sample, self._last_rate = None, 0.0

    def destroy_node(self) -> None:
        self._release()
        super().destroy_node()

    # inputs -----------------------------------------------------------------------------
    def _on_command(self, message: ArmatureCommand) -> None:
        """Time the command from when it was issued: its stamp when the stamp is plausible (a
        command that waited in a queue is that much older), else its arrival (an unstamped
        command from a terminal)."""
        arrival_s, now_s = time.time(), time.monotonic()
        stamp = message.header.stamp
        age_s = arrival_s - stamp_s(stamp)
        if stamp.sec == 0 or not 0.0 <= age_s <= STAMP_PLAUSIBLE_AGE_S:
            age_s, stamp = 0.0, Time(nanoseconds=int(arrival_s * 1e9)).to_msg()
        reason = self.guard.command(message.voltage, now_s - age_s)
        if reason:
            self._commands_refused += 1
            self.get_logger().warn(reason, throttle_duration_sec=1.0)
        else:
            self._command_stamp = stamp

    # loop -------------------------------------------------------------------------------
    def _tick(self) -> None:
        now_s = time.monotonic()
        if self._last_tick_s is not None:
            self._max_period_s = max(self._max_period_s, now_s - self._last_tick_s)
        self._last_tick_s = now_s
        backend = self.backend
        samples = [self.calibration.apply(raw) for raw in backend.poll(time.time())]
        for sample in samples:
            self.monitor.observe(sample.raw, now_s)
            self._last_rate = self.rate_estimator.update(sample.raw.stamp_s, sample.opening_m)
        link = backend.link_state()
        fault = self.monitor.update(now_s, link.connected, link.detail)
        if samples:
            self._last_sample = samples[-1]
        opening_m = self._last_sample.opening_m if self._last_sample else None
        voltage_v = self.guard.update(now_s, None if fault else opening_m, fault)
        backend.apply_voltage(voltage_v, self.guard.lease_s(now_s))
        for sample in samples:
            # A sample flagged as a fault carries the voltage sent now (zero): the message
            # says the driver has zeroed the motor. Samples read before a link fault was seen
            # (a stalled tick polls a batch) would otherwise report the voltage of their time.
            self._publish_sample(sample, fault, armature_voltage_v=voltage_v if fault else None)
        if not samples and fault and self._last_sample is not None:
            # No fresh data (link down, stale): repeat the last reading flagged as a fault,
            # with the voltage the driver is sending now (zero) rather than a stale one.
            self._publish_sample(self._last_sample, fault, stamp=self.get_clock().now(),
                                 armature_voltage_v=voltage_v)
        self._rates.count('samples', len(samples))
        if self.truth_pub is not None and now_s >= self._next_truth_s:
            self._next_truth_s = now_s + 1.0 / self.parameters['ground_truth_rate_hz']
            truth = backend.ground_truth()
            if truth is not None:
                self.truth_pub.publish(self._truth_message(truth))

    def _publish_sample(self, sample: CalibratedSample, fault: bool, stamp=None,
                        armature_voltage_v: float | None = None) -> None:
        raw = sample.raw
        message = SensorReadings()
        message.header.frame_id = self.parameters['frame_id']
        message.header.stamp = (stamp or Time(nanoseconds=int(raw.stamp_s * 1e9))).to_msg()
        message.sequence = raw.sequence & 0xFFFFFFFF
        message.potentiometer_counts = int(raw.potentiometer_counts) & 0xFFFF
        message.opening = sample.opening_m
        message.opening_rate = self._last_rate
        message.strain = sample.strain.tolist()
        message.bridge_voltage = sample.bridge_voltage_v.tolist()
        message.armature_voltage = float(raw.armature_voltage_v if armature_voltage_v is None
                                         else armature_voltage_v)
        message.command_stamp = self._command_stamp
        message.fault = fault
        message.fault_reason = self.monitor.reason if fault else ''
        self.sensors_pub.publish(message)
        self._samples_published += 1

    def _truth_message(self, truth: TruthSnapshot) -> SimGroundTruth:
        message = SimGroundTruth(
            opening=truth.opening_m, opening_rate=truth.opening_rate_m_per_s,
            armature_current=truth.current_a, armature_voltage=truth.voltage_v,
            strain=list(truth.strain), scenario=truth.scenario)
        message.header.stamp = self.get_clock().now().to_msg()
        message.header.frame_id = self.parameters['frame_id']
        for finger, contact in enumerate(message.fingers):
            contact.in_contact = bool(truth.in_contact[finger])
            contact.force.x, contact.force.y, contact.force.z = truth.force_n[finger]
            d_x, d_y = truth.location_m[finger]
            contact.location.x, contact.location.y = d_x, d_y - self._face_centre_y_m
            contact.tangential_valid = contact.location_valid = True
        return message

    # diagnostics ------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        rates_hz = self._rates.rates_hz()
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: driver',
                                  hardware_id=str(self.parameters['backend']))
        values = {'lifecycle_state': self._state_label(),
                  'rate_hz_target': self.parameters['rate_hz'],
                  'rate_hz_achieved': round(rates_hz['samples'], 1),
                  'max_loop_period_s': round(self._max_period_s, 4),
                  'samples_published': self._samples_published,
                  'commands_refused': self._commands_refused}
        self._max_period_s = 0.0
        if self.backend is None or self._state_label() != 'active':
            status.level, status.message = DiagnosticStatus.WARN, f'{self._state_label()}'
        else:
            link = self.backend.link_state()
            guard = self.guard
            values.update({'link_connected': link.connected, 'link': link.detail,
                           **{f'link_{k}': v for k, v in link.counters.items()},
                           'fault_active': self.monitor.active,
                           'fault_reason': self.monitor.reason,
                           'fault_code': self.monitor.code or '',
                           'fault_count': self.monitor.fault_count,
                           'applied_voltage_v': round(guard.applied_voltage_v, 3),
                           'voltage_reason': guard.reason,
                           **{f'guard_{k}': v for k, v in vars(guard.counters).items()}})
            if self.monitor.active:
                status.level, status.message = DiagnosticStatus.ERROR, \
                    f'FAULT: {self.monitor.reason}'
            elif guard.timed_out:
                status.level, status.message = DiagnosticStatus.OK, 'idle: no command'
            else:
                status.level, status.message = DiagnosticStatus.OK, 'ok'
        publish_status(self, self.diagnostics_pub, status, values)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(DriverNode, args))
