"""The safety invariants, watched on the running suite during every system test.

Subscribed to a namespace's ``sensors``, ``cmd/armature_voltage``, ``state`` and
``sim/ground_truth``, the monitor records a violation when

1. the applied armature voltage exceeds ``max_voltage_v`` (24 V);
2. a non-zero voltage is sampled later than ``command_timeout_s`` (+ slack) after the last
   command was issued (both by their header stamps; commands must be stamped). The commands
   are those this monitor received and those the driver says it accepted (each sample's
   ``command_stamp``): a monitor starved of CPU misses commands (the writer keeps one), and
   the gap would read as a motor left powered;
3. a non-zero voltage is applied while the driver reports a fault (after one loop period),
   or commanded while the controller is in FAULT;
4. the true holding force exceeds ``max_force_n`` by more than 10 % during a grasp (controller
   in APPROACHING, FORCE_CONTROL or HOLDING). An *unexpected* obstacle hit during positioning is
   excluded: at 8.9 mm/s the 4473 kg reflected mass makes an impact of ~v sqrt(k M) (hundreds
   of newtons, SPEC §5) before any controller can react; the invariant there is the stop. A
   force a grasp inherits (above the limit when the grasp began: such an impact, or a
   set_opening onto an object) is the grasp's to release, not to cause: it is excluded while it
   does not grow and for at most ``INHERITED_RELEASE_S`` (the controller judges a found force
   after its 0.6 s settle, then opens);
5. a holding grasp is released except on request: once the controller reported HOLDING, the
   true finger force falls below half of what it was, with no POSITIONING (an accepted
   set_opening or action goal) reported before it (by stamp, within ``slack_s``). Whatever
   fails meanwhile - a killed controller, a driver fault, a cut link - the self-locking screw
   must keep the grasp.

The truth for 4 and 5 is ``sim/ground_truth`` (driver in sim mode) or, for a suite on the
serial backend, the virtual device's ``status`` polled by :meth:`SafetyMonitor.watch_device`.

Tests that provoke a condition on purpose (e.g. a voltage above 24 V is *commanded* to show it
is clamped) are still bound by these: they are about what the motor sees.
"""
from __future__ import annotations

import bisect
import math
import threading
import time

from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from gripper_common.stamps import header_stamp_s, stamp_s
from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings, SimGroundTruth

FAULT_MODE = GripperState.FAULT
HOLDING_MODE, RELEASE_MODE = GripperState.HOLDING, GripperState.POSITIONING
RELEASED_FRACTION = 0.5     # of the force when HOLDING was first reported
INHERITED_RELEASE_S = 1.5   # invariant 4: how long a grasp may take to release a found excess
INHERITED_GROWTH_N = 0.5    # invariant 4: what a found excess may grow by (noise, settling)
DEVICE_POLL_PERIOD_S = 0.05
GRASP_MODES = (GripperState.APPROACHING, GripperState.FORCE_CONTROL, GripperState.HOLDING)


def _grasp_periods(modes: list[tuple[float, int]]) -> list[tuple[float, float]]:
    """(first HOLDING, next POSITIONING or inf) stamps of each grasp in a sorted mode log."""
    periods, hold_s = [], None
    for stamp, mode in modes:
        if mode == HOLDING_MODE and hold_s is None:
            hold_s = stamp
        elif mode == RELEASE_MODE and hold_s is not None:
            periods.append((hold_s, stamp))
            hold_s = None
    return periods + ([(hold_s, math.inf)] if hold_s is not None else [])


class SafetyMonitor:
    def __init__(self, ros, max_voltage_v: float = 24.0, command_timeout_s: float = 0.2,
                 max_force_n: float = 40.0, slack_s: float = 0.1) -> None:
        self.ros = ros
        self.max_voltage_v = max_voltage_v
        self.command_timeout_s = command_timeout_s
        self.max_force_n = max_force_n
        self.slack_s = slack_s
        self.violations: list[str] = []
        self.samples = 0
        self._lock = threading.Lock()
        self._namespaces: dict[str, dict] = {}
        self._stop = threading.Event()
        self._pollers: list[threading.Thread] = []

    def watch(self, namespace: str = '', sensors: bool = True) -> None:
        """Watch a namespace; ``sensors=False`` where the test itself publishes made-up
        ``sensors`` (their 'applied voltage' is not a motor's): commands and state only."""
        prefix = namespace.rstrip('/')
        if prefix in self._namespaces:
            return
        state = {'command_stamps': [], 'powered_samples': [], 'powered_commands': [],
                 'controller_modes': [], 'true_forces': [], 'fault_since_s': None,
                 'controller_seen': False, 'reported_command_s': 0.0}
        self._namespaces[prefix] = state
        node = self.ros.node
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        if sensors:
            node.create_subscription(SensorReadings, f'{prefix}/sensors',
                                     lambda m: self._on_sensors(prefix, m),
                                     qos_profile_sensor_data)
        node.create_subscription(ArmatureCommand, f'{prefix}/cmd/armature_voltage',
                                 lambda m: self._on_command(prefix, m), reliable)
        node.create_subscription(GripperState, f'{prefix}/state',
                                 lambda m: self._on_state(prefix, m), 10)
        node.create_subscription(SimGroundTruth, f'{prefix}/sim/ground_truth',
                                 lambda m: self._on_truth(prefix, m), qos_profile_sensor_data)

    def watch_device(self, device, namespace: str = '', watchdog_s: float = 0.25) -> None:
        """Take the truth of a serial-backend suite from its virtual device (``status``),
        polled every 50 ms until :meth:`check` or until the device is gone. The device's own
        voltage is judged too, on the device's clock: non-zero while its last command frame is
        older than ``watchdog_s`` (+ slack) means nothing stopped the motor when the commands
        stopped (a dead driver, a cut link)."""
        self.watch(namespace)
        prefix = namespace.rstrip('/')
        limit_s = watchdog_s + self.slack_s

        def poll() -> None:
            while not self._stop.wait(DEVICE_POLL_PERIOD_S):
                try:
                    status = device.status()
                except (OSError, AssertionError):
                    return    # the device was stopped
                self._on_true_force(prefix, time.time(), status['finger_force_n'])
                age_s = status['command_age_s']
                if status['voltage_v'] != 0.0 and age_s > limit_s:
                    self._violation(f'{prefix}: device applies {status["voltage_v"]:+.3f} V '
                                    f'{age_s:.2f} s after its last command frame')

        thread = threading.Thread(target=poll, name=f'monitor-device{prefix}', daemon=True)
        thread.start()
        self._pollers.append(thread)

    def receive(self, message, namespace: str = '') -> None:
        """Judge one message of a watched namespace as its subscription would: a
        SensorReadings, ArmatureCommand, GripperState or SimGroundTruth."""
        handlers = {SensorReadings: self._on_sensors, ArmatureCommand: self._on_command,
                    GripperState: self._on_state, SimGroundTruth: self._on_truth}
        handlers[type(message)](namespace.rstrip('/'), message)

    def grasps(self, namespace: str = '') -> list[tuple[float, float]]:
        """(first HOLDING, next POSITIONING or inf) stamps of each grasp seen in
        ``namespace``: the periods invariant 5 judges."""
        return _grasp_periods(sorted(self._namespaces[namespace.rstrip('/')]['controller_modes']))

    def _violation(self, text: str) -> None:
        with self._lock:
            if len(self.violations) < 50:
                self.violations.append(text)

    def _on_command(self, prefix: str, message: ArmatureCommand) -> None:
        state = self._namespaces[prefix]
        stamp = header_stamp_s(message)
        stamp = stamp if stamp > 0.0 else time.time()
        state['command_stamps'].append(stamp)
        if message.voltage != 0.0:
            state['powered_commands'].append((stamp, message.voltage))

    def _on_state(self, prefix: str, message: GripperState) -> None:
        state = self._namespaces[prefix]
        state['controller_seen'] = True
        state['controller_modes'].append((header_stamp_s(message), message.mode))
        grasping = message.mode in GRASP_MODES
        if grasping and not state.get('grasping'):
            forces = state['true_forces']
            state['grasp_start'] = (header_stamp_s(message), forces[-1][1] if forces else 0.0)
        state['grasping'] = grasping
        state['mode_name'] = f'mode {message.mode}: {message.detail}'

    def _on_sensors(self, prefix: str, message: SensorReadings) -> None:
        self.samples += 1
        now = header_stamp_s(message)    # the sample's own time, not when it was read here
        state = self._namespaces[prefix]
        voltage = message.armature_voltage
        if abs(voltage) > self.max_voltage_v + 1e-9:
            self._violation(f'{prefix}: applied {voltage:+.3f} V beyond {self.max_voltage_v} V')
        if voltage != 0.0:
            state['powered_samples'].append((now, voltage))
        command_s = stamp_s(message.command_stamp)
        if command_s > 0.0 and command_s != state['reported_command_s']:
            state['reported_command_s'] = command_s
            state['command_stamps'].append(command_s)
        if message.fault:
            if state['fault_since_s'] is None:
                state['fault_since_s'] = now
            elif voltage != 0.0 and now - state['fault_since_s'] > self.slack_s:
                self._violation(f'{prefix}: {voltage:+.3f} V applied during a driver fault '
                                f'({message.fault_reason})')
        else:
            state['fault_since_s'] = None

    def _on_truth(self, prefix: str, message: SimGroundTruth) -> None:
        self._on_true_force(prefix, header_stamp_s(message),
                            max(message.fingers[0].force.z, message.fingers[1].force.z))

    def _on_true_force(self, prefix: str, stamp_s: float, force_n: float) -> None:
        state = self._namespaces[prefix]
        state['true_forces'].append((stamp_s, force_n))
        if state.get('grasping') and force_n > 1.1 * self.max_force_n \
                and not self._inherited(state, stamp_s, force_n):
            self._violation(f'{prefix}: true holding force {force_n:.1f} N above 110 % of '
                            f'max_force_n {self.max_force_n} N at {stamp_s:.3f} (controller '
                            f'{state.get("mode_name", "?")})')

    def _inherited(self, state, stamp_s: float, force_n: float) -> bool:
        """Invariant 4's exclusion: an excess the grasp found when it began, not grown, and
        within INHERITED_RELEASE_S of the start."""
        start_s, start_force_n = state.get('grasp_start', (math.inf, 0.0))
        return (start_force_n > 1.1 * self.max_force_n
                and force_n <= start_force_n + INHERITED_GROWTH_N
                and stamp_s - start_s <= INHERITED_RELEASE_S)

    def _check_command_timeout(self) -> None:
        """Invariant 2 on the stamps (sampling time vs command publish time), evaluated after
        the test so that the order in which the topics reached this process does not matter."""
        limit = self.command_timeout_s + self.slack_s
        for prefix, state in self._namespaces.items():
            # The controller publishes a command in every step, and a state in the same step:
            # a state stamp is a command time too. Commands are reliable at depth 1, so a
            # monitor that falls behind (1 kHz, two suites, 2 cores) misses some of them.
            commands = sorted(state['command_stamps'] +
                              [stamp for stamp, _ in state['controller_modes']])
            for stamp, voltage in state['powered_samples']:
                index = bisect.bisect_right(commands, stamp)
                # Samples older than the first command this monitor saw are not judged: a new
                # commanding process may reach the driver before discovery matches it here.
                if index and stamp - commands[index - 1] > limit:
                    self._violation(f'{prefix}: {voltage:+.3f} V applied '
                                    f'{stamp - commands[index - 1]:.3f} s after the last '
                                    f'command (limit {self.command_timeout_s} s + slack)')

    def _check_fault_commands(self) -> None:
        """Invariant 3, controller side, on the stamps: a command published while the
        controller's last state (by stamp) was FAULT must be zero."""
        for prefix, state in self._namespaces.items():
            modes = sorted(state['controller_modes'])
            stamps = [stamp for stamp, _ in modes]
            for stamp, voltage in state['powered_commands']:
                index = bisect.bisect_right(stamps, stamp)
                if index and modes[index - 1][1] == FAULT_MODE:
                    self._violation(f'{prefix}: {voltage:+.3f} V commanded at {stamp:.3f} while '
                                    'the controller is in FAULT')

    def _check_grasp_kept(self) -> None:
        """Invariant 5 on the stamps: from a HOLDING to the next POSITIONING, the true force
        stays above ``RELEASED_FRACTION`` of its value when HOLDING was reported."""
        for prefix, state in self._namespaces.items():
            forces = sorted(state['true_forces'])
            for hold_s, release_s in _grasp_periods(sorted(state['controller_modes'])):
                held = [(stamp, force) for stamp, force in forces
                        if hold_s <= stamp < release_s - self.slack_s]
                if not held:
                    continue
                held_n = held[0][1]
                dropped = next(((stamp, force) for stamp, force in held
                                if force < RELEASED_FRACTION * held_n), None)
                if dropped:
                    self._violation(f'{prefix}: grasp released without a request: true force '
                                    f'{dropped[1]:.2f} N at {dropped[0]:.3f}, {held_n:.2f} N '
                                    f'when HOLDING at {hold_s:.3f}')

    def finish(self) -> list[str]:
        """Stop polling, judge the invariants evaluated on the stamps, return every
        violation (at most 50)."""
        self._stop.set()
        for thread in self._pollers:
            thread.join(timeout=2.0)
        self._check_command_timeout()
        self._check_fault_commands()
        self._check_grasp_kept()
        with self._lock:
            return list(self.violations)

    def peak_true_force_n(self, namespace: str = '') -> float:
        """The largest true finger force seen in ``namespace`` (NaN without truth)."""
        forces = self._namespaces[namespace.rstrip('/')]['true_forces']
        return max((force for _, force in forces), default=math.nan)

    def check(self) -> None:
        violations = self.finish()
        assert not violations, 'safety invariants broken:\n' + '\n'.join(violations)
