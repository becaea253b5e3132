"""Mode transitions, stall detection, stale data and faults on synthetic measurements."""
from __future__ import annotations

import pytest

from gripper_control.controller import NO_SAMPLE_YET, GripperController, Measurement
from gripper_control.modes import Fault, Mode, refusal_code
from gripper_control.supervisor import (
    TRANSITION_TABLE,
    TRANSITIONS,
    StallDetector,
    Supervisor,
    TransitionError,
)
from gripper_control.time_optimal import PlantModel

DT = 0.002


class Feed:
    """Feeds the controller synthetic samples at 500 Hz."""

    def __init__(self, controller: GripperController) -> None:
        self.c = controller
        self.seq = 0

    def __call__(self, opening_m: float, forces=(0.0, 0.0), *, fault: bool = False,
                 reason: str = '', new: bool = True):
        if new:
            self.seq += 1
        m = Measurement(stamp_s=self.seq * DT, opening_m=opening_m, finger_forces_n=forces,
                        sequence=self.seq, fault=fault, fault_reason=reason)
        return self.c.step(m, DT)


@pytest.fixture
def feed(description) -> Feed:
    f = Feed(GripperController(description))
    for _ in range(5):
        f(0.05)
    return f


def test_stall_detector_needs_a_full_window_without_progress():
    s = StallDetector(window_s=0.5, progress_m=1e-4)
    assert not any(s.update(t * 0.01, 0.01, True) for t in range(50))
    assert s.update(0.5, 0.01, True)
    s.reset()
    # Steady progress of 1 mm/s is never a stall.
    assert not any(s.update(t * 0.01, 0.01 - t * 1e-5, True) for t in range(200))
    # Not driving resets it.
    assert not s.update(3.0, 0.0, False)


def test_stall_detector_restarts_its_window_after_a_gap_in_the_samples():
    s = StallDetector(window_s=0.5, progress_m=1e-4, max_gap_s=0.1)
    assert not any(s.update(t * 0.01, 0.01, True) for t in range(20))
    # a 0.4 s pause of the stream: no command went out, the motor stopped; not a stall
    assert not any(s.update(0.59 + t * 0.01, 0.01, True) for t in range(50))
    assert s.update(1.09, 0.01, True), 'a full window without progress after the gap is one'
    s.reset()
    # the watchdog stepping on one sample again and again adds no time
    assert not any(s.update(0.2, 0.01, True) for _ in range(100))


def test_positioning_stops_on_unexpected_contact(feed):
    assert feed.c.set_opening(0.03).success
    result = feed(0.05)
    assert result.state.mode == Mode.POSITIONING and result.voltage_v < 0.0
    for _ in range(3):
        result = feed(0.0499, forces=(6.0, 6.0))
    assert result.state.mode == Mode.STOPPED_ON_CONTACT
    assert result.voltage_v == 0.0
    assert 'unexpected contact' in result.state.detail


def test_goal_with_max_force_holds_on_contact_and_reports_stalled(feed):
    assert feed.c.command_gripper(0.03, 10.0).success
    feed(0.05)
    for _ in range(3):
        result = feed(0.0499, forces=(6.0, 6.0))
    assert result.state.mode == Mode.FORCE_CONTROL
    assert result.state.target_force_n == 10.0
    for _ in range(int(1.0 / DT)):    # the force held on contact is judged after settle_s
        result = feed(0.0499, forces=(10.0, 10.0))
    assert result.state.mode == Mode.HOLDING and result.voltage_v == 0.0
    status = feed.c.goal_status()
    assert status.done and status.stalled and not status.reached_goal


def test_stall_without_progress_stops_the_move(feed):
    assert feed.c.set_opening(0.03).success
    result = None
    for _ in range(int(0.7 / DT)):
        result = feed(0.05)          # the opening never changes: jammed
        if result.state.mode != Mode.POSITIONING:
            break
    assert result.state.stalled
    assert result.state.mode == Mode.STOPPED_ON_CONTACT
    assert 'stalled' in result.state.detail and result.voltage_v == 0.0


def test_stale_data_faults_and_recovers(feed):
    assert feed.c.set_opening(0.03).success
    result = feed(0.05)
    repeats = int(feed.c.config.stale_timeout_s / DT) + 5
    for _ in range(repeats):
        result = feed(0.05, new=False)   # the same sample again
    assert result.state.mode == Mode.FAULT and result.voltage_v == 0.0
    assert refusal_code(result.state.detail) == Fault.STALE_DATA
    assert not feed.c.set_opening(0.03).success
    for _ in range(int((feed.c.config.fault_recovery_s + 0.1) / DT)):
        result = feed(0.05)
    assert result.state.mode == Mode.IDLE
    assert feed.c.set_opening(0.03).success


def test_measurement_fault_zeroes_the_voltage(feed):
    feed.c.set_opening(0.03)
    feed(0.05)
    result = feed(0.05, fault=True, reason='potentiometer stuck')
    assert result.state.mode == Mode.FAULT and result.voltage_v == 0.0
    assert refusal_code(result.state.detail) == Fault.SENSOR_FAULT
    assert 'potentiometer stuck' in result.state.detail    # the driver's reason, quoted


def test_the_first_fault_stays_the_detail_while_fault_is_latched(feed):
    """A sensor fault, then the stale data that follows it (the driver stalls): the detail
    keeps the root cause, the later fault is kept beside it; out of FAULT a new fault is a
    new root cause."""
    feed.c.set_opening(0.03)
    feed(0.05)
    result = feed(0.05, fault=True, reason='saturated: strain gauge 6 saturated')
    assert result.state.mode == Mode.FAULT
    for _ in range(int(feed.c.config.stale_timeout_s / DT) + 5):
        result = feed(0.05, new=False)   # no new sample: stale on top of the sensor fault
    assert result.state.mode == Mode.FAULT
    assert refusal_code(result.state.detail) == Fault.SENSOR_FAULT
    assert 'saturated' in result.state.detail, result.state.detail
    supervisor = feed.c.supervisor
    assert refusal_code(supervisor.latest_fault) == Fault.STALE_DATA
    assert supervisor.later_faults > 0
    refused = feed.c.set_opening(0.03)
    assert not refused.success and 'saturated' in refused.message
    for _ in range(int((feed.c.config.fault_recovery_s + 0.1) / DT)):
        result = feed(0.05)
    assert result.state.mode == Mode.IDLE and supervisor.latest_fault is None
    for _ in range(int(feed.c.config.stale_timeout_s / DT) + 5):
        result = feed(0.05, new=False)
    assert refusal_code(result.state.detail) == Fault.STALE_DATA


def test_stop_holds_with_zero_voltage(feed):
    feed.c.set_opening(0.03)
    feed(0.05)
    assert feed.c.stop().success
    result = feed(0.05)
    assert result.state.mode == Mode.IDLE and result.voltage_v == 0.0


def test_state_snapshot_has_nan_targets_when_idle(feed):
    state = feed(0.05).state
    assert state.target_opening_m != state.target_opening_m
    assert state.target_force_n != state.target_force_n


def test_no_sample_yet_waits_idle_at_zero_volts_then_runs_at_once(description):
    """Before the first sample the controller waits IDLE at 0 V and says so; it is no FAULT
    (a driver still activating at start-up), so the first samples need no fault recovery."""
    c = GripperController(description)
    for _ in range(int(3.0 * c.config.stale_timeout_s / DT)):
        result = c.step(None, DT)
        assert result.voltage_v == 0.0 and result.state.mode == Mode.IDLE
    assert result.state.detail == NO_SAMPLE_YET
    result = c.step(Measurement(stamp_s=1.0, opening_m=0.05, finger_forces_n=(0.0, 0.0),
                                opening_rate_m_per_s=0.0), DT)
    assert result.state.mode == Mode.IDLE
    assert c.set_opening(0.04).success


def test_transition_table_lists_every_mode_and_fault_leaves_only_for_idle():
    assert {target for _, target, _ in TRANSITION_TABLE} == set(Mode)
    assert all((mode, Mode.FAULT) in TRANSITIONS for mode in Mode)
    assert {target for source, target in TRANSITIONS if source == Mode.FAULT} == \
        {Mode.FAULT, Mode.IDLE}


def test_a_change_outside_the_table_is_refused(description):
    supervisor = Supervisor(PlantModel.from_description(description),
                            description.stroke.min_opening_m)
    supervisor.fault('stale_data: test')
    with pytest.raises(TransitionError, match='FAULT -> POSITIONING'):
        supervisor._enter(Mode.POSITIONING, 'not from FAULT')
    assert supervisor.mode == Mode.FAULT
