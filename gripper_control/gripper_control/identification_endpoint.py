"""The controller node's identification: service ``identify``, topic ``identified_plant``.

``identify`` (std_srvs/Trigger) starts the excitation through the core
(:meth:`GripperController.identify`) and answers at once, accepted or refused with the reason
(``"<code>: <text>"``). Progress shows on ``state`` (mode IDENTIFYING). When the excitation
plan ends, its fit (gripper_control.identification, about 1 s) runs in a worker thread while
the end stops are searched, so that the control loop keeps its rate; once both are done the
fit is put in the stops' line (IdentifiedPlant.through). The result goes out on
``identified_plant``
(gripper_msgs/IdentifiedPlant, reliable, transient local, so the last one waits for late
subscribers). If ``identification_apply`` is set (the default), it is also put to work
(:meth:`GripperController.use_model`, which takes a model only while IDLE and says why
not). A stopped excitation, or a record the fit refuses, is published with success false and
the reason.

``identify_blocked`` (std_srvs/Trigger) starts the blocked force per volt's ramp on the object
held now (:meth:`GripperController.identify_blocked`, :mod:`gripper_control.blocked_gain`);
its fit (a line through about a thousand samples) is published on the same topic, with the
free identification's last result carried along (and the other way round), and applied to the
force regulator as the free one is.

The result is applied in the node's executor (a timer polls the worker): the core is only
touched there.
"""
from __future__ import annotations

import concurrent.futures
import copy
import dataclasses
import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from gripper_msgs.msg import IdentifiedPlant

RESULT_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
POLL_PERIOD_S = 0.1


POTENTIOMETER_FIELDS = ('closed_stop_counts', 'closed_stop_counts_stddev', 'open_stop_counts',
                        'open_stop_counts_stddev', 'metres_per_count', 'metres_per_count_stddev',
                        'potentiometer_offset', 'potentiometer_offset_stddev',
                        'closed_stop_error', 'open_stop_error')
BLOCKED_ESTIMATES = ('blocked_force_per_volt', 'blocked_friction_voltage')
BLOCKED_VALUES = (*BLOCKED_ESTIMATES, *(f'{name}_stddev' for name in BLOCKED_ESTIMATES),
                  'blocked_residual_rms')          # NaN until identify_blocked has run
BLOCKED_FIELDS = (*BLOCKED_VALUES, 'blocked_samples', 'blocked_applied', 'blocked_message')


def fill_sweep(message: IdentifiedPlant, sweep) -> None:
    """The sweep's points (gripper_control.identification.SweepPoint) into the arrays."""
    for field, attribute in (('sweep_frequency', 'frequency_hz'),
                             ('sweep_gain', 'gain_m_per_v'), ('sweep_phase', 'phase_deg'),
                             ('sweep_model_gain', 'model_gain_m_per_v'),
                             ('sweep_model_phase', 'model_phase_deg'),
                             ('sweep_nominal_gain', 'nominal_gain_m_per_v'),
                             ('sweep_nominal_phase', 'nominal_phase_deg')):
        setattr(message, field, [float(getattr(point, attribute)) for point in sweep])


def fill_potentiometer(message: IdentifiedPlant, check) -> None:
    """The end stops' check (gripper_control.end_stops.PotentiometerCheck)."""
    per_count, per_count_sd, offset, offset_sd = check.line()
    message.potentiometer_checked = check.complete
    message.potentiometer_message = check.summary()
    message.closed_stop_counts = check.closed.counts
    message.closed_stop_counts_stddev = check.closed.counts_stddev
    message.open_stop_counts = check.open.counts
    message.open_stop_counts_stddev = check.open.counts_stddev
    message.metres_per_count, message.metres_per_count_stddev = per_count, per_count_sd
    message.potentiometer_offset, message.potentiometer_offset_stddev = offset, offset_sd
    message.closed_stop_error = check.nominal_error_m(check.closed)
    message.open_stop_error = check.nominal_error_m(check.open)


class IdentificationEndpoint:
    """Owns the service, the topic and the worker; ``node.core`` is the controller core."""

    def __init__(self, node, apply: bool, end_stops: bool = True) -> None:
        self.node = node
        self.apply = apply
        self.end_stops = end_stops
        self.publisher = node.create_publisher(IdentifiedPlant, 'identified_plant', RESULT_QOS)
        node.create_service(Trigger, 'identify', self._on_identify)
        node.create_service(Trigger, 'identify_blocked', self._on_identify_blocked)
        self._worker = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self._fitting: concurrent.futures.Future | None = None
        self._run = None                 # the run whose result is still to be published
        self._blocked_run = None         # likewise, of identify_blocked
        self._last: IdentifiedPlant | None = None
        node.create_timer(POLL_PERIOD_S, self._poll)

    def _on_identify(self, request, response):
        if self._answer(response, lambda core: core.identify(end_stops=self.end_stops)):
            self._run = self.node.core.identification
        return response

    def _on_identify_blocked(self, request, response):
        if self._answer(response, lambda core: core.identify_blocked()):
            self._blocked_run = self.node.core.blocked_identification
        return response

    def _answer(self, response, start) -> bool:
        """Start a run through ``start(core)``; the reply into ``response``; accepted?"""
        if self.node.latest_sample_missing():
            response.success, response.message = False, \
                'no_sensor_data: no sensor data yet (is the driver running?)'
            return False
        reply = start(self.node.core)
        response.success, response.message = reply.success, reply.message
        # rclpy ties a log call's line to one severity: one line each
        if reply.success:
            self.node.get_logger().info(reply.message)
        else:
            self.node.get_logger().warn(reply.message)
        return reply.success

    def _poll(self) -> None:
        self._poll_blocked()
        run = self._run
        if run is None:
            return
        core = self.node.core
        if run.aborted is not None:
            self._run, self._fitting = None, None
            self._publish(self._message(False, f'excitation stopped: {run.aborted}', run))
            return
        if self._fitting is None and run.plan_done:
            # the plan's fit runs while the end stops are searched
            self._fitting = self._worker.submit(run.fit_plan, core.model)
        if not run.done or self._fitting is None or not self._fitting.done():
            return
        future, self._fitting, self._run = self._fitting, None, None
        try:
            fit = future.result().through(run.check)
        except ValueError as error:
            self._publish(self._message(False, f'fit refused: {error}', run))
            return
        message = self._message(True, 'identified', run)
        for field, estimate in (('c1', fit.c1_m_per_v_s2), ('c2', fit.c2_per_s),
                                ('friction_voltage', fit.friction_voltage_v),
                                ('backlash', fit.backlash_m)):
            setattr(message, field, estimate.value)
            setattr(message, f'{field}_stddev', estimate.stddev)
        message.residual_rms = fit.residual_rms_m
        fill_sweep(message, fit.sweep)
        if fit.potentiometer is not None:
            fill_potentiometer(message, fit.potentiometer)
        if self.apply:
            reply = core.use_model(fit.model(core.model, core.description.potentiometer))
            message.applied = reply.success
            message.message = f'identified; {reply.message}'
            if reply.success and message.potentiometer_checked:
                message.message += (' (c1 per metre of the description\'s potentiometer line '
                                    'until the checked line is loaded)')
        self._publish(message)

    def _poll_blocked(self) -> None:
        run = self._blocked_run
        if run is None or not run.done:
            return
        self._blocked_run = None
        core = self.node.core
        if self._last is None:
            message = self._message(False, 'not identified (identify_blocked only)', None)
        else:
            message = copy.deepcopy(self._last)
            message.header.stamp = self.node.get_clock().now().to_msg()
        message.blocked, message.blocked_applied = True, False
        message.nominal_blocked_force_per_volt = self.node.nominal_model.blocked_force_n_per_v
        message.blocked_samples = len(run.forces_n)
        try:
            fit = run.fit()
        except ValueError as error:
            message.success = False
            for field in BLOCKED_VALUES:
                setattr(message, field, math.nan)
            message.message = message.blocked_message = f'blocked fit refused: {error}'
            self._publish(message)
            return
        for field, estimate in zip(BLOCKED_ESTIMATES, (fit.gain_n_per_v, fit.friction_voltage_v),
                                   strict=True):
            setattr(message, field, estimate.value)
            setattr(message, f'{field}_stddev', estimate.stddev)
        message.blocked_residual_rms, message.success = fit.residual_rms_n, True
        text = f'blocked force per volt identified: {fit.gain_n_per_v.value:.3f} N/V'
        if self.apply:
            reply = core.use_model(dataclasses.replace(
                core.model, blocked_force_n_per_v=fit.gain_n_per_v.value))
            message.blocked_applied = reply.success
            text += '; the force regulator uses it' if reply.success else f'; {reply.message}'
        message.message = message.blocked_message = text
        self._publish(message)

    def _message(self, success: bool, text: str, run) -> IdentifiedPlant:
        nominal = self.node.nominal_model
        nan = math.nan
        message = IdentifiedPlant(success=success, message=text,
                                  samples=0 if run is None else run.samples,
                                  c1=nan, c1_stddev=nan, c2=nan, c2_stddev=nan,
                                  friction_voltage=nan, friction_voltage_stddev=nan,
                                  backlash=nan, backlash_stddev=nan, residual_rms=nan,
                                  nominal_c1=nominal.c1_m_per_v_s2,
                                  nominal_c2=nominal.c2_per_s, applied=False,
                                  potentiometer_message='not checked')
        for field in POTENTIOMETER_FIELDS:
            setattr(message, field, nan)
        if self._last is not None:      # the last blocked result goes along
            for field in BLOCKED_FIELDS:
                setattr(message, field, getattr(self._last, field))
        else:
            for field in BLOCKED_VALUES:
                setattr(message, field, nan)
            message.blocked_message = 'not identified'
        message.nominal_blocked_force_per_volt = nominal.blocked_force_n_per_v
        line = self.node.core.description.potentiometer
        message.nominal_metres_per_count = line.metres_per_count
        message.nominal_potentiometer_offset = line.offset_m
        message.header.stamp = self.node.get_clock().now().to_msg()
        return message

    def _publish(self, message: IdentifiedPlant) -> None:
        self._last = message
        if message.success:
            self.node.get_logger().info(f'identified_plant: {message.message}')
        else:
            self.node.get_logger().warn(f'identified_plant: {message.message}')
        self.publisher.publish(message)

    def close(self) -> None:
        self._worker.shutdown(wait=False, cancel_futures=True)
