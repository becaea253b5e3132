"""gripper_common.rates on its own: the windows the nodes' /diagnostics report."""
from __future__ import annotations

from gripper_common.rates import DelayWindow, RateWindow


def test_rates_are_counts_over_the_window_and_the_window_restarts():
    now = [10.0]
    window = RateWindow('steps', 'faults', clock=lambda: now[0])
    for _ in range(50):
        window.count('steps')
    window.count('faults', 3)
    now[0] = 12.0
    assert window.rates_hz() == {'steps': 25.0, 'faults': 1.5}
    now[0] = 13.0
    assert window.rates_hz() == {'steps': 0.0, 'faults': 0.0}


def test_delays_give_median_p99_and_max_then_restart_and_parse_back():
    window = DelayWindow()
    assert window.summary() == 'none recorded'
    for k in range(1, 101):           # 1 .. 100 ms
        window.record(k * 1e-3)
    summary = window.summary()
    assert summary == '50.00 / 99.00 / 100.00 ms over 100'   # nearest rank
    assert DelayWindow.parse(summary) == (50.0, 99.0, 100.0)
    assert window.summary() == 'none recorded'
    assert DelayWindow.parse('none recorded') is None
