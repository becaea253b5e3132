"""The controller node's mode-change log lines (gripper_control.mode_log), without ROS."""
from __future__ import annotations

from gripper_control.mode_log import LogLevel, ModeChangeLog
from gripper_control.modes import Mode


def _levels(log: ModeChangeLog, changes) -> list[LogLevel]:
    lines, previous = [], None
    for now_s, mode in changes:
        lines.append(log.line(previous, mode, 'detail', now_s).level)
        previous = mode
    return lines


def test_a_grasp_logs_each_mode_it_passes_at_info():
    log = ModeChangeLog(summary_s=60.0)
    levels = _levels(log, [(0.0, Mode.IDLE), (1.0, Mode.APPROACHING), (3.0, Mode.FORCE_CONTROL),
                           (5.0, Mode.HOLDING), (9.0, Mode.POSITIONING), (12.0, Mode.IDLE)])
    assert levels == [LogLevel.INFO] * 6


def test_re_regulations_of_a_held_grasp_are_one_info_line_per_period():
    log = ModeChangeLog(summary_s=60.0)
    changes = [(0.0, Mode.APPROACHING), (2.0, Mode.FORCE_CONTROL), (4.0, Mode.HOLDING)]
    # A re-regulation every 1.25 s for 2 min: 96 cycles, 192 mode changes.
    t = 4.0
    for _ in range(96):
        changes += [(t + 0.5, Mode.FORCE_CONTROL), (t + 1.25, Mode.HOLDING)]
        t += 1.25
    levels = _levels(log, changes)
    assert levels[:3] == [LogLevel.INFO] * 3
    cycles = levels[3:]
    assert cycles.count(LogLevel.INFO) == 2, 'one INFO line per 60 s of re-regulation'
    assert cycles[0] == LogLevel.INFO            # the first re-regulation is said at once
    line = log.line(Mode.HOLDING, Mode.FORCE_CONTROL, 'regulating', t + 200.0)
    # 47 cycles since the second INFO line (at 64.5 s), and this one.
    assert line.level == LogLevel.INFO and '48 times' in line.text, line.text


def test_a_new_request_after_re_regulations_is_info_again():
    log = ModeChangeLog(summary_s=60.0)
    levels = _levels(log, [(0.0, Mode.FORCE_CONTROL), (1.0, Mode.HOLDING),
                           (2.0, Mode.FORCE_CONTROL), (3.0, Mode.HOLDING),
                           (4.0, Mode.FORCE_CONTROL), (5.0, Mode.HOLDING),
                           (6.0, Mode.POSITIONING), (8.0, Mode.APPROACHING),
                           (9.0, Mode.FORCE_CONTROL), (10.0, Mode.HOLDING),
                           (11.0, Mode.FORCE_CONTROL)])
    info, debug = LogLevel.INFO, LogLevel.DEBUG
    assert levels == [info, info, info, debug, debug, debug, info, info, info, info, info]
