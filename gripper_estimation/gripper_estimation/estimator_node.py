"""Node ``contact_estimator`` (executable ``estimator``): contact from the eight strain gauges.

A thin node over the ROS-free :class:`~gripper_estimation.estimator.ContactEstimator`. For every
``sensors`` sample (gripper_msgs/SensorReadings, sensor-data QoS) it hands the eight strains,
the opening and per-gauge saturation flags (from the bridge voltages at the A/D's limit codes)
to the core and publishes, stamped with the sample's stamp:

- ``contact`` (gripper_msgs/ContactEstimate, reliable, keep last 10), one per sample, with
  the slip warning of a held grasp (face load, friction use, slip and its probability:
  :mod:`gripper_estimation.face_load`);
- ``finger1/wrench``, ``finger2/wrench`` (geometry_msgs/WrenchStamped, sensor-data QoS) for
  valid estimates;
- ``contact_markers`` (visualization_msgs/MarkerArray, reliable, keep last 1) for RViz or
  Foxglove, at most ``marker_rate_hz`` (default 10, judged on the samples' stamps) while
  ``markers_enabled``: a sphere at each finger's contact location and an arrow along each
  finger's force, 1 cm per N, in the finger frames; DELETE when there is no contact
  (:mod:`gripper_estimation.markers`). Turning them off deletes them once.

A sample the driver marks ``fault=True`` is not given to the core: the estimate is invalid with
the driver's reason. NaN/inf or wrongly sized strains are refused by the core with a reason;
the node never stops on bad input.

Finger frames (``finger1_frame_id`` / ``finger2_frame_id``, default ``gripper_finger1`` /
``gripper_finger2``), origin at the centre of the finger face: z normal to the face, pointing
from the face into the object (F_z = holding force); y along the beam, from the face centre
towards the tip; x completes a right-handed frame. Force in N; torque in N m is the moment of
the contact force about the face centre, torque = r x F with r = (x, y, 0) the contact location.

Service ``tare`` (std_srvs/Trigger) zeroes the gauges through the core when the evidence says
the fingers are free (the opening far from the object, the fingers moving without a force
change, or no force rise against the free reference) and refuses on evidence of contact or
with no evidence; ``tare_free`` (std_srvs/Trigger) zeroes them on the user's word, whatever
the evidence. Both reply ``"<code>: <text>"`` (gripper_estimation.tare.TareEvidence /
TareRefusal). Without any tare the core zeroes itself in the first second with the fingers
free by the opening or by motion (the start-up zero). ``/diagnostics`` once per second: input
and estimate rates, residual, drift and offset per gauge, tare state, free reference, invalid
count and the last reason.

Parameters (declared with ranges; the gripper description comes from DeclaredParameters):
``method`` (model | decoupled | nn), ``model_file`` (empty = the shipped network),
``calibration_file`` (empty = the report's nominal gauge coefficients), ``markers_enabled``,
``marker_rate_hz``, ``finger1_frame_id`` / ``finger2_frame_id``, contact thresholds, noise
sigma, filter window, residual limit, tare window and evidence, start-up zero, grasp-check
thresholds, the slip warning (``slip_friction_coefficient``, ``slip_warning_fraction``,
``slip_min_probability``, ``slip_filter_samples``).
A bad value or an unloadable model file at start-up ends the node (exit code 2, the reason
names the parameter or the file). At run time a change is checked first (refused with a
reason), then recorded; the next sensor sample rebuilds the core with it, keeping the tare.
"""
from __future__ import annotations

import pathlib
import sys
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from gripper_common.diagnostics import publish_status
from gripper_common.node_runner import run_node
from gripper_common.parameters import DeclaredParameters, ParameterError
from gripper_common.rates import RateWindow
from gripper_common.stamps import header_stamp_s
from gripper_description.description import GripperDescription, ParameterSpec
from gripper_estimation.contact_detection import ContactDetectionConfig
from gripper_estimation.estimator import (
    METHODS,
    ContactEstimator,
    ContactEstimatorConfig,
    ValidityConfig,
)
from gripper_estimation.gauge_calibration import GaugeSensitivity
from gripper_estimation.grasp import GraspClass, GraspConfig
from gripper_estimation.markers import StampRateLimiter, contact_markers, deleted_markers
from gripper_estimation.messages import (
    empty_estimate,
    estimate_message,
    invalid_estimate,
    sample_inputs,
    wrench_messages,
)
from gripper_estimation.neural import DEFAULT_MODEL_FILE, ModelFileError, OneHiddenLayerNetwork
from gripper_estimation.tare import TareConfig
from gripper_msgs.msg import ContactEstimate, SensorReadings

_DEFAULTS = ContactEstimatorConfig()
# The URDF's finger frames (gripper_description/urdf, before its prefix): the frames of
# finger{1,2}/wrench and of contact_markers.
FINGER_FRAMES = ('gripper_finger1', 'gripper_finger2')

NODE_PARAMETERS = [
    ParameterSpec('method', _DEFAULTS.method,
                  'estimation method: model (full inverse of eqs 4.34-4.44), decoupled '
                  '(eqs 4.45, 5.49-5.51 with F_x = F_y = 0) or nn (trained network)'),
    ParameterSpec('model_file', '',
                  'network file (.npz) for method nn; empty = the network shipped with '
                  'gripper_estimation'),
    ParameterSpec('calibration_file', '',
                  'gauge calibration (.npz written by `gripper calibrate`) for method model; '
                  'empty = the report\'s nominal coefficients'),
    ParameterSpec('contact_on_threshold_n', _DEFAULTS.contact.on_threshold_n,
                  'a finger comes into contact when its F_z rises above this, N', 0.0, 100.0),
    ParameterSpec('contact_off_threshold_n', _DEFAULTS.contact.off_threshold_n,
                  'a finger leaves contact when its F_z falls below this (must be below '
                  'contact_on_threshold_n), N', 0.0, 100.0),
    ParameterSpec('strain_sigma', _DEFAULTS.strain_sigma,
                  'gauge noise per sample, one standard deviation (dimensionless strain)',
                  1.0e-10, 1.0e-3),
    ParameterSpec('strain_drift_per_sqrt_s', _DEFAULTS.strain_drift_per_sqrt_s,
                  "the gauges' zero drift while a finger touches (the zero cannot follow it), "
                  'a random walk per gauge: strain per sqrt(s); the validity residual counts '
                  'it beside the noise', 0.0, 1.0e-3),
    ParameterSpec('filter_samples', _DEFAULTS.filter_samples,
                  'moving-average window at the sensor rate, samples (1 = no filtering)',
                  1, 1000),
    ParameterSpec('residual_limit', _DEFAULTS.validity.residual_limit,
                  'an estimate whose normalised fit residual exceeds this is invalid (gauge '
                  'fault, misalignment or a load the model lacks); dimensionless', 0.1, 1.0e6),
    ParameterSpec('tare_window_samples', _DEFAULTS.tare.window_samples,
                  'readings averaged by a tare, samples', 1, 100000),
    ParameterSpec('tare_free_opening_margin_m', _DEFAULTS.tare.free_opening_margin_m,
                  'the fingers are free by the opening from object_width_m plus this, m (with '
                  'no object width: the open quarter of the stroke)', 0.0, 0.1),
    ParameterSpec('startup_zero_s', _DEFAULTS.tare.startup_s,
                  'the start-up zero averages this long of samples with the fingers free by '
                  'the opening or by motion, s', 0.0, 60.0),
    ParameterSpec('grasp_edge_margin_m', _DEFAULTS.grasp.edge_margin_m,
                  'a contact closer than this to a face edge is an improper grasp, m',
                  0.0, 0.05),
    ParameterSpec('grasp_tangential_fraction', _DEFAULTS.grasp.tangential_fraction,
                  'tangential force above this fraction of F_z means a tilted object',
                  0.0, 10.0),
    ParameterSpec('grasp_location_confidence_k', _DEFAULTS.grasp.location_confidence_k,
                  'a contact location whose stddev exceeds 2 mm (not determined) still counts as '
                  'away from the edges when this many stddevs around it lie inside the face '
                  'less the edge margin; stddevs', 0.0, 10.0),
    ParameterSpec('slip_friction_coefficient', _DEFAULTS.slip.friction_coefficient,
                  'the least static friction coefficient of the objects to hold: slip is '
                  'warned at slip_warning_fraction of it', 0.01, 2.0),
    ParameterSpec('slip_warning_fraction', _DEFAULTS.slip.warning_fraction,
                  'slip is reported once the friction use (face load over the normal forces) '
                  'exceeds this share of slip_friction_coefficient', 0.05, 1.0),
    ParameterSpec('slip_min_probability', _DEFAULTS.slip.min_probability,
                  'slip is reported when the friction use is above the warning level with at '
                  'least this probability', 0.5, 0.999999),
    ParameterSpec('slip_filter_samples', _DEFAULTS.slip.filter_samples,
                  "moving-average window of the face load at the sensor rate, samples",
                  1, 10000),
    ParameterSpec('object_width_m', 0.0,
                  'width of the object to hold, checked against the opening, m (0 = unknown, '
                  'no check)', 0.0, 0.2),
    ParameterSpec('finger1_frame_id', FINGER_FRAMES[0],
                  'frame of finger1/wrench and of its contact_markers (the URDF\'s '
                  '<prefix>gripper_finger1)'),
    ParameterSpec('finger2_frame_id', FINGER_FRAMES[1],
                  'frame of finger2/wrench and of its contact_markers (the URDF\'s '
                  '<prefix>gripper_finger2)'),
    ParameterSpec('markers_enabled', True,
                  'publish contact_markers (visualization_msgs/MarkerArray: contact spheres '
                  'and force arrows, 1 cm per N); false deletes them once'),
    ParameterSpec('marker_rate_hz', 10.0,
                  'at most this many contact_markers per second, on the samples\' stamps, Hz',
                  0.1, 100.0),
]
# Parameters that go into the core's configuration (a change rebuilds the core).
CORE_PARAMETERS = frozenset(spec.name for spec in NODE_PARAMETERS) - {
    'finger1_frame_id', 'finger2_frame_id', 'markers_enabled', 'marker_rate_hz'}
CONTACT_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
# Displays want the latest markers, not a backlog.
MARKER_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)
# A display drops markers this many marker periods (at least 1 s) after the last ones, so
# they vanish if the estimator stops.
MARKER_LIFETIME_PERIODS = 3.0
DIAGNOSTICS_PERIOD_S = 1.0


def model_path(value: str) -> pathlib.Path:
    """The network file of parameter ``model_file`` (empty = the shipped default)."""
    return pathlib.Path(value).expanduser() if value.strip() else DEFAULT_MODEL_FILE


def estimator_config(values: Mapping[str, Any]) -> tuple[ContactEstimatorConfig | None, str]:
    """The core's configuration from the node's parameter values, or (None, why not).

    The reason names the parameter (and the file, for the model file). Reading the model file
    is the only effect; nothing is changed.
    """
    method = values['method']
    if method not in METHODS:
        return None, f'method={method!r} is not one of {", ".join(METHODS)}'
    on_n, off_n = values['contact_on_threshold_n'], values['contact_off_threshold_n']
    if not off_n < on_n:
        return None, (f'contact_off_threshold_n={off_n} must be below '
                      f'contact_on_threshold_n={on_n}')
    width_m = values['object_width_m']
    config = replace(
        _DEFAULTS,
        method=method,
        strain_sigma=values['strain_sigma'],
        strain_drift_per_sqrt_s=values['strain_drift_per_sqrt_s'],
        filter_samples=values['filter_samples'],
        contact=ContactDetectionConfig(on_threshold_n=on_n, off_threshold_n=off_n),
        grasp=replace(GraspConfig(), edge_margin_m=values['grasp_edge_margin_m'],
                      tangential_fraction=values['grasp_tangential_fraction'],
                      location_confidence_k=values['grasp_location_confidence_k'],
                      object_width_m=width_m if width_m > 0.0 else None),
        tare=replace(TareConfig(), window_samples=values['tare_window_samples'],
                     free_opening_margin_m=values['tare_free_opening_margin_m'],
                     startup_s=values['startup_zero_s']),
        validity=replace(ValidityConfig(), residual_limit=values['residual_limit']),
        slip=replace(_DEFAULTS.slip, friction_coefficient=values['slip_friction_coefficient'],
                     warning_fraction=values['slip_warning_fraction'],
                     min_probability=values['slip_min_probability'],
                     filter_samples=values['slip_filter_samples']),
        model_file=model_path(values['model_file']),
        calibration_file=(pathlib.Path(values['calibration_file']).expanduser()
                          if values['calibration_file'].strip() else None),
    )
    reason = config.check()
    if reason:
        return None, f'estimator configuration refused: {reason}'
    if method == 'nn' or values['model_file'].strip():
        try:
            OneHiddenLayerNetwork.load(config.model_file)
        except ModelFileError as error:
            return None, f'model_file: {error}'
    if config.calibration_file is not None:
        try:
            GaugeSensitivity.load(config.calibration_file)
        except ValueError as error:
            return None, f'calibration_file: {error}'
    return config, ''


INVALID_LOG_PERIOD_S = 60.0   # an invalid-estimate WARN at most this often, s


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__('contact_estimator')
        self.parameters = DeclaredParameters(self, NODE_PARAMETERS)
        self.description: GripperDescription = self.parameters.description()
        config, reason = estimator_config(self.parameters.values)
        if config is None:
            raise ParameterError(f'invalid parameters: {reason}')
        try:
            self.core = ContactEstimator(config, self.description)
        except ValueError as error:  # ModelFileError is one; the core names the cause
            raise ParameterError(f'invalid parameters: {error}') from error
        # Intent recorded by the parameter callback, applied by the sample loop.
        self._pending_config: ContactEstimatorConfig | None = None
        self._reconfigure_error = ''
        self._last_estimate: ContactEstimate | None = None
        # the messages of every sample, filled in place (README, Load and soak)
        self._estimate_out = empty_estimate()
        self._wrenches_out = [WrenchStamped(), WrenchStamped()]
        self._inputs = self._estimates = 0
        self._invalid_count = 0
        self._last_invalid_reason = ''
        self._rates = RateWindow('input', 'estimate')
        self._marker_limiter = StampRateLimiter()
        self._markers_shown = False     # whether the last markers published had any ADD
        self.add_on_set_parameters_callback(self._check_parameters)
        self.parameters.on_change(self._record_parameters)

        self.contact_pub = self.create_publisher(ContactEstimate, 'contact', CONTACT_QOS)
        self.wrench_pubs = [
            self.create_publisher(WrenchStamped, f'finger{i}/wrench', qos_profile_sensor_data)
            for i in (1, 2)]
        self.markers_pub = self.create_publisher(MarkerArray, 'contact_markers', MARKER_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.sensors_sub = self.create_subscription(
            SensorReadings, 'sensors', self._on_sensors, qos_profile_sensor_data)
        # Single-threaded executor: the tare reply and the samples never run concurrently.
        self.create_service(Trigger, 'tare', self._on_tare)
        self.create_service(Trigger, 'tare_free', self._on_tare_free)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self.get_logger().info(
            f'estimating with method {config.method} from {self.sensors_sub.topic_name}')

    # parameters ---------------------------------------------------------------------------
    def _check_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Refuse a change the core cannot be built with (no side effects here)."""
        names = {p.name for p in parameters}
        if not names & CORE_PARAMETERS:
            return SetParametersResult(successful=True)
        values = dict(self.parameters.values)
        for parameter in parameters:
            if parameter.name in CORE_PARAMETERS:
                values[parameter.name] = parameter.value
        try:
            _, reason = estimator_config(values)
        except (TypeError, ValueError) as error:  # wrong types are refused by DeclaredParameters
            reason = f'{", ".join(sorted(names))}: {error}'
        return SetParametersResult(successful=not reason, reason=reason)

    def _record_parameters(self, changed: set[str]) -> None:
        if changed & CORE_PARAMETERS:
            config, reason = estimator_config(self.parameters.values)
            if config is None:  # checked before acceptance; only a vanished file gets here
                self._reconfigure_error = reason
                self.get_logger().error(f'parameter change not applied: {reason}')
            else:
                self._pending_config = config

    def _apply_pending_config(self) -> None:
        config, self._pending_config = self._pending_config, None
        try:
            core = ContactEstimator(config, self.description)
        except ValueError as error:
            self._reconfigure_error = str(error)
            self.get_logger().error(f'estimator not reconfigured, keeping the old one: {error}')
            return
        # Keep the tare offsets and drift state across the rebuild when the tare is unchanged
        # (the core has no reconfigure call; its zero tracker is the only state worth keeping).
        zero = getattr(self.core, 'zero', None)
        if zero is not None and hasattr(core, 'zero') and config.tare == self.core.config.tare:
            core.zero = zero
        self.core = core
        self._reconfigure_error = ''
        self.get_logger().info(f'estimator reconfigured: method {config.method}')

    # the sample loop ----------------------------------------------------------------------
    def _on_sensors(self, message: SensorReadings) -> None:
        self._inputs += 1
        self._rates.count('input')
        if self._pending_config is not None:
            self._apply_pending_config()
        if message.fault:
            reason = f'driver reports a sensor fault: {message.fault_reason or "no reason given"}'
            estimate = invalid_estimate(message.header, reason, self.core.config.method,
                                        self._last_estimate)
            result = None
        else:
            strain, opening_m, saturated = sample_inputs(message, self.description.bridge)
            result = self.core.update(header_stamp_s(message), strain, opening_m,
                                      saturated)
            estimate = estimate_message(result, message.header, into=self._estimate_out)
        if not estimate.valid:
            self._invalid_count += 1
            self._last_invalid_reason = estimate.invalid_reason
            # a repeated condition: one line a minute at most, the count and the last
            # reason on /diagnostics (a 1 s throttle printed 58 lines in a 10 min hold whose
            # fit residual hovered about its limit)
            self.get_logger().warn(
                f'invalid estimate: {estimate.invalid_reason} ({self._invalid_count} '
                'invalid so far; /diagnostics counts them)',
                throttle_duration_sec=INVALID_LOG_PERIOD_S)
        self.contact_pub.publish(estimate)
        self._last_estimate = estimate
        self._estimates += 1
        self._rates.count('estimate')
        frames = (self.parameters['finger1_frame_id'], self.parameters['finger2_frame_id'])
        self._publish_markers(estimate, frames)
        # The wrenches are filled only for a listener: at 500 Hz filling two unheard
        # WrenchStamped cost 8 % of the node's CPU (py-spy), and a subscription count is 1 us.
        if result is not None and result.valid and any(
                publisher.get_subscription_count() for publisher in self.wrench_pubs):
            for publisher, wrench in zip(
                    self.wrench_pubs, wrench_messages(result, message.header.stamp, frames,
                                                      into=self._wrenches_out),
                    strict=True):
                publisher.publish(wrench)

    def _publish_markers(self, estimate: ContactEstimate, frames: tuple[str, str]) -> None:
        """contact_markers at most at marker_rate_hz on the stamps; once all-DELETE when the
        markers were turned off while some were shown."""
        if not self.parameters['markers_enabled']:
            if self._markers_shown:
                self.markers_pub.publish(deleted_markers(estimate.header.stamp, frames))
                self._markers_shown = False
            self._marker_limiter.reset()
            return
        rate_hz = self.parameters['marker_rate_hz']
        if not self._marker_limiter.due(header_stamp_s(estimate), rate_hz):
            return
        markers = contact_markers(estimate, frames, lifetime_s=max(
            1.0, MARKER_LIFETIME_PERIODS / rate_hz))
        self.markers_pub.publish(markers)
        self._markers_shown = any(m.action == m.ADD for m in markers.markers)

    # tare ---------------------------------------------------------------------------------
    def _on_tare(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.core.tare()
        if response.success:
            self.get_logger().info(response.message)
        else:
            self.get_logger().warn(response.message)
        return response

    def _on_tare_free(self, request: Trigger.Request,
                      response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.core.tare_free()
        if response.success:
            self.get_logger().info(f"tare_free: zeroed on the user's word, not on evidence: "
                                   f'{response.message}')
        else:
            self.get_logger().warn(f'tare_free: {response.message}')
        return response

    # diagnostics --------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        rates_hz = self._rates.rates_hz()
        input_rate_hz, estimate_rate_hz = rates_hz['input'], rates_hz['estimate']
        core = self.core.diagnostics()
        tare_state = ('not tared' if core.tare_stamp_s is None
                      else f'tared at t={core.tare_stamp_s:.3f} s')
        values: dict[str, Any] = {
            'method': self.core.config.method,
            'input_rate_hz': round(input_rate_hz, 1),
            'estimate_rate_hz': round(estimate_rate_hz, 1),
            'samples_received': self._inputs,
            'estimates_published': self._estimates,
            'residual': f'{core.residual:.3g}',
            'force_z_mismatch_n': f'{core.force_z_mismatch_n:.3g}',
            'tare_state': tare_state,
            'free_reference': core.free_reference or "none: the gauges' nominal zero",
            **{f'drift_gauge_{i + 1}': f'{d:.3e}' for i, d in enumerate(core.drift)},
            **{f'offset_gauge_{i + 1}': f'{o:.3e}' for i, o in enumerate(core.offsets)},
            'invalid_count': self._invalid_count,
            'last_invalid_reason': self._last_invalid_reason,
            'reconfigure_error': self._reconfigure_error,
        }
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: estimator',
                                  hardware_id=self.sensors_sub.topic_name)
        last = self._last_estimate
        if input_rate_hz == 0.0:
            status.level = DiagnosticStatus.WARN
            status.message = f'no sensor data on {self.sensors_sub.topic_name}'
        elif last is not None and not last.valid:
            status.level, status.message = DiagnosticStatus.WARN, f'invalid: {last.invalid_reason}'
        elif self._reconfigure_error:
            status.level = DiagnosticStatus.WARN
            status.message = f'parameter change not applied: {self._reconfigure_error}'
        else:
            status.level = DiagnosticStatus.OK
            grasp = GraspClass(last.grasp).name if last is not None else 'none'
            status.message = f'{grasp}: {last.grasp_detail}' if last is not None else 'ok'
        publish_status(self, self.diagnostics_pub, status, values)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(EstimatorNode, args))

