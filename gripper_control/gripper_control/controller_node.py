"""Node ``gripper_controller`` (executable ``controller``): the hybrid force/position controller.

A thin node over :class:`gripper_control.controller.GripperController` (STYLE: the loop owns
the state). Service and action callbacks validate and record an intent and answer at once;
the loop steps the core with the latest sensor sample - on every sample by default (least
latency: at 8.9 mm/s each millisecond of delay is 9 um of travel), or on a timer at
``control_rate_hz`` - and publishes ``cmd/armature_voltage``, ``state`` and ``joint_states``.

- services ``set_opening`` (SetOpening), ``set_force`` (SetForce), ``stop`` (Trigger),
  ``identify`` and ``identify_blocked`` (Trigger) with their results on ``identified_plant``
  (:mod:`gripper_control.identification_endpoint`); the parameters ``plant.c1_m_per_v_s2``,
  ``plant.c2_per_s`` and ``plant.blocked_force_n_per_v`` take a unit's identified constants
  from a params file;
- actions ``gripper_command`` (gripper_msgs GripperCommand), ``gripper_cmd``
  (control_msgs/action/GripperCommand, what MoveIt's gripper controller sends) and
  ``parallel_gripper_cmd`` (control_msgs/action/ParallelGripperCommand, a JointState for the
  ``joint_name`` of joint_states): one goal path (:class:`GoalKind` reads each goal as an
  opening and a force limit for GripperController.command_gripper, and writes its feedback and
  result from the core's state and goal_status). Feedback at ``feedback_rate_hz``; a newer goal
  on any of them, or a service intent, preempts the active goal (aborted, with the result so
  far); cancel stops and holds; a refused goal is rejected, its reason logged (rosout);
- one single-threaded executor: callbacks never run concurrently (the action's execute is a
  coroutine that awaits between feedbacks), so the core needs no lock;
- the holding force is eq. 4.45 on the sensor strains (gripper_estimation.beam, the one
  definition); ``contact`` from the estimator is watched, for diagnostics, and read only
  while a slip reflex is armed (gripper_control.slip_reflex: its slip verdict);
- ``joint_states`` (sensor_msgs/JointState, sensor-data QoS), one per step, stamped with the
  sample it stepped on: position = opening (m), velocity = opening rate (m/s), effort =
  holding force (N). The controller publishes it, as ros2_control's joint state broadcaster
  does: it is the node that has the force without depending on the estimator.
"""
from __future__ import annotations

import dataclasses
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from control_msgs.action import GripperCommand as ControlGripperCommand
from control_msgs.action import ParallelGripperCommand
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gripper_common.diagnostics import publish_status
from gripper_common.node_runner import run_node
from gripper_common.parameters import DeclaredParameters, ParameterError
from gripper_common.qos import COMMAND_QOS, LATEST_SAMPLE_QOS
from gripper_common.rates import DelayWindow, RateWindow
from gripper_common.stamps import header_stamp_s
from gripper_control.controller import (
    ControllerState,
    GripperController,
    Measurement,
    measurement_from_strain,
)
from gripper_control.identification_endpoint import IdentificationEndpoint
from gripper_control.mode_log import LogLevel, ModeChangeLog
from gripper_control.modes import (
    JointCommand,
    Mode,
    Refusal,
    Reply,
    controller_config,
    controller_parameter_specs,
    read_joint_command,
    validate_opening_intent,
)
from gripper_control.slip_reflex import SlipObservation
from gripper_control.time_optimal import PlantModel
from gripper_description.description import ParameterSpec
from gripper_estimation.beam import BeamSections
from gripper_msgs.action import GripperCommand
from gripper_msgs.msg import ArmatureCommand, ContactEstimate, GripperState, SensorReadings
from gripper_msgs.srv import SetForce, SetOpening

# The one actuated joint of gripper_description/urdf (position = opening, m) and the frame of
# joint_states; the URDF prefixes both (``left_gripper_opening``) for two grippers on one robot.
OPENING_JOINT_NAME = 'gripper_opening'
GRIPPER_FRAME = 'gripper'

NODE_PARAMETERS = [
    ParameterSpec('control_rate_hz', 0.0, 'control loop rate, Hz; 0 = step at the sensor rate, on '
                  'each sample (least latency)', 0.0, 2000.0, read_only=True),
    ParameterSpec('watchdog_rate_hz', 50.0, 'with control at the sensor rate: rate of the check '
                  'for missing samples (stale data -> FAULT), Hz', 5.0, 1000.0, read_only=True),
    ParameterSpec('state_rate_hz', 50.0, 'rate of the state topic, Hz', 1.0, 1000.0),
    ParameterSpec('feedback_rate_hz', 20.0, 'rate of the action feedback, Hz', 1.0, 200.0),
    ParameterSpec('stamp_max_age_s', 1.0, 'a sample stamped further than this from the node\'s '
                  'clock (stale or future) counts as a sensor fault, s', 0.01, 3600.0),
    ParameterSpec('contact_max_age_s', 1.0, 'the estimator counts as absent when its last '
                  'contact estimate is older than this, s', 0.05, 60.0),
    ParameterSpec('reregulation_log_s', 60.0, 'a held grasp\'s re-regulations (HOLDING -> '
                  'FORCE_CONTROL -> HOLDING) are logged at INFO at most once per this period, '
                  'with their count, the rest at DEBUG, s', 0.0, 3600.0, read_only=True),
    ParameterSpec('joint_name', OPENING_JOINT_NAME, 'name of the opening joint in joint_states '
                  '(the URDF\'s <prefix>gripper_opening: set it to the prefixed name)'),
    ParameterSpec('frame_id', GRIPPER_FRAME, 'frame of joint_states'),
    ParameterSpec('plant.c1_m_per_v_s2', 0.0, 'c1 of eq. 2.16 identified on this unit (gripper '
                  'identify --out writes it); 0 = the description\'s', 0.0, 1.0,
                  read_only=True),
    ParameterSpec('plant.c2_per_s', 0.0, 'c2 of eq. 2.16 identified on this unit (effective: '
                  'back EMF and viscous friction); 0 = the description\'s', 0.0, 1000.0,
                  read_only=True),
    ParameterSpec('plant.blocked_force_n_per_v', 0.0, 'the blocked force per volt (eq. 2.15 at '
                  's = 0, the force regulator\'s gain) identified on this unit (gripper '
                  'identify --blocked --out writes it); 0 = the description\'s', 0.0, 1000.0,
                  read_only=True),
    ParameterSpec('identification_end_stops', True, 'identify also checks the potentiometer '
                  'line against both end stops (drives the fingers fully closed, then open)',
                  read_only=True),
    ParameterSpec('identification_apply', True, 'control with the result of an identification '
                  '(service identify) as soon as it is fitted', read_only=True),
]
# The parameters that carry a unit's identified constants: PlantModel field of each.
UNIT_PARAMETERS = {'plant.c1_m_per_v_s2': 'c1_m_per_v_s2', 'plant.c2_per_s': 'c2_per_s',
                   'plant.blocked_force_n_per_v': 'blocked_force_n_per_v'}
# After the process was held up, how long the loop waits for the samples that arrived meanwhile
# before it judges the data stale (ControllerNode._held_up): the driver's command timeout, so a
# dead driver is still reported within stale_timeout_s + this of the last sample.
STALL_GRACE_S = 0.2
# The controller's configuration (gripper_control.modes.ControllerConfig and its sections)
# declares its own parameters: each field's range and description are written beside it.


@dataclass(frozen=True)
class GoalKind:
    """One action on the controller's one goal path: how its goal reads as the gripper's
    command (or a refusal), and how its feedback and result are written from the core's state.
    ``result(state, reached_goal, stalled)``; feedback is a result so far."""

    name: str
    action: type
    command: Callable[[object], JointCommand | Reply]
    result: Callable[[ControllerState, bool, bool], object]
    feedback: Callable[[ControllerState], object]


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__('gripper_controller')
        specs = NODE_PARAMETERS + controller_parameter_specs()
        self.parameters = DeclaredParameters(self, specs)
        self.description = self.parameters.description()
        try:
            config = controller_config(self.parameters.values)
        except ValueError as error:
            raise ParameterError(str(error)) from error
        self.sections = BeamSections.from_params(self.description.beam)
        self.nominal_model = PlantModel.from_description(self.description)
        model = self._unit_model()
        departure = model.departure(self.nominal_model)
        if departure:
            raise ParameterError(f'the plant.* parameters: {departure}')
        self.core = GripperController(self.description, config, model=model)
        self._latest: Measurement | None = None
        self._last_step_s: float | None = None
        self._last_state_s = 0.0
        self._last_mode: Mode | None = None
        self._mode_log = ModeChangeLog(self.parameters['reregulation_log_s'])
        self._contact_s: float | None = None
        self._goal_handle = None
        self._rates = RateWindow('steps')
        self._sample_to_command = DelayWindow()   # sample stamp -> command stamp, s
        self._stamps_out_of_order = 0
        self._stamps_stale = 0
        self._later_fault_kinds: set[str] = set()
        self._last_arrival_s: float | None = None   # monotonic, the latest sample's arrival
        self._last_timer_s: float | None = None     # the loop timer's previous call
        # _held_up: the grace after a hold-up, and the latest sample it was given for.
        self._grace_until_s = 0.0
        self._grace_for: float | None = -1.0

        self.voltage_pub = self.create_publisher(ArmatureCommand, 'cmd/armature_voltage',
                                                 COMMAND_QOS)
        self.state_pub = self.create_publisher(GripperState, 'state', 10)
        self.joint_pub = self.create_publisher(JointState, 'joint_states',
                                               qos_profile_sensor_data)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._on_sample_step = self.parameters['control_rate_hz'] == 0.0
        self.create_subscription(SensorReadings, 'sensors', self._on_sensors,
                                 LATEST_SAMPLE_QOS)
        # Only its arrival is watched: taken serialized (raw), a ContactEstimate costs no
        # Python message at all (a deserialized one built two FingerContacts per sample).
        self.create_subscription(ContactEstimate, 'contact', self._on_contact, LATEST_SAMPLE_QOS,
                                 raw=True)
        self.create_service(SetOpening, 'set_opening', self._on_set_opening)
        self.create_service(SetForce, 'set_force', self._on_set_force)
        self.create_service(Trigger, 'stop', self._on_stop)
        self.identification = IdentificationEndpoint(
            self, self.parameters['identification_apply'],
            self.parameters['identification_end_stops'])
        kinds = self._goal_kinds()
        self._actions = [self._serve(kind) for kind in kinds]
        if self._on_sample_step:
            self.create_timer(1.0 / self.parameters['watchdog_rate_hz'], self._watchdog)
        else:
            self.create_timer(1.0 / self.parameters['control_rate_hz'], self._control_timer)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info('ready: set_opening, set_force, stop, ' + ', '.join(
            kind.name for kind in kinds))
        model = self.core.model
        given = [name for name in UNIT_PARAMETERS if self.parameters[name]]
        self.get_logger().info(
            f'plant: c1 {model.c1_m_per_v_s2:.4e} m/(V s^2), c2 {model.c2_per_s:.3f} 1/s, '
            f'blocked force per volt {model.blocked_force_n_per_v:.3f} N/V ('
            + (f'identified: {", ".join(given)}' if given else "the description's") + ')')

    def _unit_model(self) -> PlantModel:
        """The description's model, with this unit's identified c1, c2 and blocked force per
        volt where given (:data:`UNIT_PARAMETERS`, 0 = not given)."""
        nominal = self.nominal_model
        return dataclasses.replace(nominal, **{
            field: self.parameters[name] or getattr(nominal, field)
            for name, field in UNIT_PARAMETERS.items()})

    def latest_sample_missing(self) -> bool:
        return self._latest is None

    # inputs ----------------------------------------------------------------------------
    def _on_sensors(self, message: SensorReadings) -> None:
        strain = list(message.strain)
        if len(strain) != 8:
            return
        stamp_s = header_stamp_s(message)
        self._last_arrival_s = time.monotonic()
        if self._latest is not None and stamp_s < self._latest.stamp_s:
            self._stamps_out_of_order += 1   # older than what the loop has: dropped
            return
        age_s = time.time() - stamp_s
        fault, fault_reason = message.fault, message.fault_reason
        if abs(age_s) > self.parameters['stamp_max_age_s']:
            self._stamps_stale += 1
            fault, fault_reason = True, f'sample stamps {age_s:+.3f} s off this node\'s clock'
        self._latest = measurement_from_strain(
            self.sections, strain, stamp_s=stamp_s, opening_m=message.opening,
            opening_rate_m_per_s=message.opening_rate,
            armature_voltage_v=message.armature_voltage, sequence=message.sequence,
            fault=fault, fault_reason=fault_reason,
            potentiometer_counts=int(message.potentiometer_counts))
        if self._on_sample_step:
            self._step()

    def _on_contact(self, serialized: bytes) -> None:
        """Watched for its arrival; read (deserialized) only while a slip reflex is armed,
        for its slip verdict."""
        self._contact_s = time.monotonic()
        if self.core.supervisor.reflex.armed:
            message = deserialize_message(serialized, ContactEstimate)
            self.core.observe_slip(header_stamp_s(message), SlipObservation(
                bool(message.slip), float(message.face_load), float(message.friction_use)))

    def _reply(self, response, reply: Reply):
        """Fill a SetOpening/SetForce/Trigger response; a refusal's message is
        ``"<code>: <text>"`` (gripper_control.modes.refusal_code reads the code)."""
        response.success, response.message = reply.success, reply.message
        if not reply.success:
            self.get_logger().warn(reply.message)
        return response

    def _intent(self, response, accept):
        """Apply an intent; an accepted one preempts the active goal."""
        if self._latest is None:
            refusal = Reply.refused(Refusal.NO_SENSOR_DATA,
                                    'no sensor data yet (is the driver running?)')
            response.success, response.message = refusal.success, refusal.message
            return response
        reply = accept()
        if reply.success:
            self._goal_handle = None
        return self._reply(response, reply)

    def _on_set_opening(self, request, response):
        return self._intent(response, lambda: self.core.set_opening(request.opening))

    def _on_set_force(self, request, response):
        width = request.expected_width if request.expected_width != 0.0 else None
        force = request.force if request.level == SetForce.Request.CUSTOM else None
        return self._intent(response, lambda: self.core.set_force(
            force, int(request.level), width, int(request.slip_reflex)))

    def _on_stop(self, request, response):
        return self._intent(response, self.core.stop)

    # actions ---------------------------------------------------------------------------
    def _goal_kinds(self) -> list[GoalKind]:
        """The three actions: gripper_msgs' own, and control_msgs' two (what MoveIt and
        ros2_controllers-style clients send), all on the same command path."""
        def finite(value: float) -> float:
            return _finite_or(value, 0.0)

        def own_result(state, reached, stalled):
            return GripperCommand.Result(
                opening=finite(state.opening_m), force=finite(state.holding_force_n),
                stalled=stalled, reached_goal=reached)

        def control_result(state, reached, stalled, kind=ControlGripperCommand.Result):
            return kind(position=finite(state.opening_m), effort=finite(state.holding_force_n),
                        stalled=stalled, reached_goal=reached)

        def parallel_result(state, reached, stalled, kind=ParallelGripperCommand.Result):
            return kind(state=self._joint_state(state), stalled=stalled, reached_goal=reached)

        joint_name = self.parameters['joint_name']
        return [
            GoalKind(
                'gripper_command', GripperCommand,
                command=lambda goal: JointCommand(goal.opening, goal.max_force),
                result=own_result,
                feedback=lambda state: GripperCommand.Feedback(
                    opening=finite(state.opening_m), force=finite(state.holding_force_n),
                    mode=int(state.mode))),
            GoalKind(
                'gripper_cmd', ControlGripperCommand,
                command=lambda goal: JointCommand(goal.command.position,
                                                  goal.command.max_effort),
                result=control_result,
                feedback=lambda state: control_result(
                    state, False, bool(state.stalled), ControlGripperCommand.Feedback)),
            GoalKind(
                'parallel_gripper_cmd', ParallelGripperCommand,
                command=lambda goal: _either(*read_joint_command(
                    goal.command.name, goal.command.position, goal.command.velocity,
                    goal.command.effort, joint_name)),
                result=parallel_result,
                feedback=lambda state: parallel_result(
                    state, False, bool(state.stalled), ParallelGripperCommand.Feedback)),
        ]

    def _serve(self, kind: GoalKind) -> ActionServer:
        async def execute(goal_handle):
            return await self._execute_goal(kind, goal_handle)
        return ActionServer(
            self, kind.action, kind.name, execute_callback=execute,
            goal_callback=lambda goal: self._on_goal(kind, goal),
            handle_accepted_callback=lambda handle: self._on_goal_accepted(kind, handle),
            cancel_callback=lambda _: CancelResponse.ACCEPT)

    def _goal_command(self, kind: GoalKind, goal) -> JointCommand | Reply:
        """The goal as the gripper's command, or the refusal (the same checks as set_opening
        and command_gripper: NaN, out of stroke, force beyond max_force_n, ...)."""
        command = kind.command(goal)
        if isinstance(command, Reply):
            return command
        _, refusal = validate_opening_intent(command.opening_m, command.max_force_n,
                                             self.description.stroke, self.core.config)
        if refusal is None and self._latest is None:
            refusal = Reply.refused(Refusal.NO_SENSOR_DATA, 'no sensor data yet')
        if refusal is None and self.core.state.mode == Mode.FAULT:
            refusal = Reply.refused(Refusal.IN_FAULT, 'the controller is in FAULT')
        return command if refusal is None else refusal

    def _on_goal(self, kind: GoalKind, goal) -> GoalResponse:
        command = self._goal_command(kind, goal)
        if isinstance(command, Reply):
            self.get_logger().warn(f'{kind.name} goal rejected: {command.message}')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_goal_accepted(self, kind: GoalKind, goal_handle) -> None:
        command = self._goal_command(kind, goal_handle.request)
        reply = command if isinstance(command, Reply) else \
            self.core.command_gripper(command.opening_m, command.max_force_n)
        if not reply.success:   # the state changed since the goal was accepted (a FAULT)
            self.get_logger().warn(f'{kind.name}: {reply.message}')
        self._goal_handle = goal_handle if reply.success else None
        goal_handle.execute()

    def _sleep(self, seconds: float) -> Future:
        """A future done after ``seconds``: the action's execute coroutine awaits it, so the
        single-threaded executor keeps serving the loop meanwhile."""
        future = Future()

        def done() -> None:
            self.destroy_timer(timer)
            future.set_result(None)
        timer = self.create_timer(seconds, done)
        return future

    async def _execute_goal(self, kind: GoalKind, goal_handle):
        period = 1.0 / self.parameters['feedback_rate_hz']
        while True:
            state = self.core.state
            if self._goal_handle is not goal_handle:   # preempted by a newer intent
                self.get_logger().info(f'{kind.name} goal aborted: preempted by a newer goal '
                                       'or service call')
                goal_handle.abort()
                return kind.result(state, False, False)
            if goal_handle.is_cancel_requested:
                self.core.stop()
                self._goal_handle = None
                goal_handle.canceled()
                return kind.result(self.core.state, False, False)
            status = self.core.goal_status()
            if state.mode == Mode.FAULT:
                self._goal_handle = None
                self.get_logger().warn(f'{kind.name} goal aborted: {state.detail}')
                goal_handle.abort()
                return kind.result(state, False, False)
            if status is not None and status.done:
                self._goal_handle = None
                goal_handle.succeed()
                return kind.result(state, status.reached_goal, status.stalled)
            goal_handle.publish_feedback(kind.feedback(state))
            await self._sleep(period)

    # loop ------------------------------------------------------------------------------
    def _held_up(self, now_s: float, period_s: float) -> bool:
        """Whether this call of the loop's timer is to wait for the samples that arrived while
        the process itself was held up (more than two timer periods since the previous call):
        after such a stall the executor runs the ready timers before the ready subscriptions,
        so those samples are still waiting, and judged now the data would be 'stale'. The
        first hold-up since the latest sample gives them STALL_GRACE_S: until then a call
        that would find the data stale is skipped (the first sample taken steps the core);
        after it the data is judged, however late the calls come. (A controller held up
        0.95 s on a starved core declared stale_data with a fresh sample waiting, and latched
        that instead of the sensor fault the sample carried.)"""
        previous, self._last_timer_s = self._last_timer_s, now_s
        arrived_s = self._last_arrival_s
        if arrived_s is not None and now_s - arrived_s <= self.core.config.stale_timeout_s:
            return False     # fresh data: nothing to wait for
        if previous is not None and now_s - previous > 2.0 * period_s and \
                self._grace_for != arrived_s:
            self._grace_for = arrived_s
            self._grace_until_s = now_s + STALL_GRACE_S
        return self._grace_for == arrived_s and now_s < self._grace_until_s

    def _watchdog(self) -> None:
        """Step without a new sample when none arrived for a watchdog period, so that stale
        data still reaches the core (which then goes to FAULT)."""
        now_s = time.monotonic()
        period_s = 1.0 / self.parameters['watchdog_rate_hz']
        if self._held_up(now_s, period_s):
            return
        if self._last_step_s is None or now_s - self._last_step_s > period_s:
            self._step()

    def _control_timer(self) -> None:
        """The loop at ``control_rate_hz``: a step on the latest sample."""
        if not self._held_up(time.monotonic(), 1.0 / self.parameters['control_rate_hz']):
            self._step()

    def _step(self) -> None:
        now_s = time.monotonic()
        dt_s = 0.0 if self._last_step_s is None else now_s - self._last_step_s
        self._last_step_s = now_s
        result = self.core.step(self._latest, dt_s)
        command = ArmatureCommand(voltage=float(result.voltage_v))
        issued = self.get_clock().now()
        command.header.stamp = issued.to_msg()
        self.voltage_pub.publish(command)
        self._rates.count('steps')
        state = result.state
        if self._latest is not None:
            self._sample_to_command.record(issued.nanoseconds * 1e-9 - self._latest.stamp_s)
            self._publish_joint_state(state, self._latest.stamp_s)
        if state.mode == Mode.FAULT:
            self._log_later_fault(state.detail)
        if state.mode != self._last_mode or \
                now_s - self._last_state_s >= 1.0 / self.parameters['state_rate_hz']:
            if state.mode != self._last_mode:
                self._later_fault_kinds.clear()
                line = self._mode_log.line(self._last_mode, Mode(state.mode), state.detail,
                                           now_s)
                if line.level == LogLevel.INFO:
                    self.get_logger().info(line.text)
                else:
                    self.get_logger().debug(line.text)
            self._last_mode = state.mode
            self._last_state_s = now_s
            self._publish_state(state)

    def _log_later_fault(self, root: str) -> None:
        """Log each new kind of fault reported while FAULT is latched (the state's detail
        keeps the first one, the root cause): once per kind, numbers aside."""
        latest = self.core.supervisor.latest_fault
        if latest is None or latest == root:
            return
        kind = re.sub(r'[-+]?\d[\d.]*', '#', latest)
        if kind in self._later_fault_kinds or kind == re.sub(r'[-+]?\d[\d.]*', '#', root):
            return
        self._later_fault_kinds.add(kind)
        self.get_logger().warn(f'FAULT still {root!r}; since then also: {latest}')

    def _publish_joint_state(self, state, stamp_s: float) -> None:
        self.joint_pub.publish(self._joint_state(state, stamp_s))

    def _joint_state(self, state: ControllerState, stamp_s: float | None = None) -> JointState:
        """``state`` as joint_states publishes it, stamped with its sample (by default the
        latest one)."""
        if stamp_s is None:
            stamp_s = self._latest.stamp_s if self._latest is not None else 0.0
        message = JointState(name=[self.parameters['joint_name']],
                             position=[state.opening_m],
                             velocity=[state.opening_rate_m_per_s])
        if math.isfinite(state.holding_force_n):
            message.effort = [state.holding_force_n]
        message.header.frame_id = self.parameters['frame_id']
        message.header.stamp = Time(nanoseconds=int(stamp_s * 1e9)).to_msg()
        return message

    def _publish_state(self, state) -> None:
        message = GripperState(
            mode=int(state.mode), opening=state.opening_m,
            opening_rate=state.opening_rate_m_per_s, target_opening=state.target_opening_m,
            holding_force=state.holding_force_n, target_force=state.target_force_n,
            armature_voltage=state.voltage_v, at_target=bool(state.at_target),
            stalled=bool(state.stalled), detail=state.detail,
            slip_reflex=bool(state.slip_reflex_armed),
            slip_reflex_steps=int(state.slip_reflex_steps), slipping=bool(state.slipping))
        message.header.stamp = self.get_clock().now().to_msg()
        self.state_pub.publish(message)

    def _publish_diagnostics(self) -> None:
        now_s = time.monotonic()
        achieved_rate_hz = self._rates.rates_hz()['steps']
        state = self.core.state
        estimator_age = None if self._contact_s is None else now_s - self._contact_s
        estimator_ok = estimator_age is not None and \
            estimator_age < self.parameters['contact_max_age_s']
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: controller')
        if state.mode == Mode.FAULT:
            status.level, status.message = DiagnosticStatus.ERROR, f'FAULT: {state.detail}'
        elif not estimator_ok:
            status.level, status.message = DiagnosticStatus.WARN, \
                'no contact estimate (estimator not running?): control continues on eq. 4.45'
        else:
            status.level, status.message = DiagnosticStatus.OK, Mode(state.mode).name
        plant = self.core.plant_check.verdict()
        if plant.drifted and status.level == DiagnosticStatus.OK:
            status.level, status.message = DiagnosticStatus.WARN, plant.text
        values = {'mode': Mode(state.mode).name, 'detail': state.detail,
                  'plant_model': plant.text,
                  'control_rate_hz_achieved': round(achieved_rate_hz, 1),
                  'sample_to_command_ms': self._sample_to_command.summary(),
                  'voltage_v': round(state.voltage_v, 3),
                  'estimator_age_s': 'never' if estimator_age is None else round(estimator_age, 3),
                  'stamps_out_of_order': f'{self._stamps_out_of_order} samples with out-of-order '
                                         'stamps dropped',
                  'stamps_stale': f'{self._stamps_stale} samples with stamps off the clock',
                  'force_zero_n': ', '.join(f'finger {i + 1} {offset:+.3f}' for i, offset in
                                            enumerate(self.core.force_zero.offsets))}
        supervisor = self.core.supervisor
        if state.mode == Mode.FAULT:
            # The detail is the root cause; what was reported since is beside it.
            values['fault_latest'] = supervisor.latest_fault or state.detail
            values['faults_since_root'] = supervisor.later_faults
        publish_status(self, self.diagnostics_pub, status, values)


def _finite_or(value: float, fallback: float) -> float:
    return value if math.isfinite(value) else fallback


def _either(command: JointCommand | None, refusal: Reply | None) -> JointCommand | Reply:
    return refusal if refusal is not None else command


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(ControllerNode, args))
