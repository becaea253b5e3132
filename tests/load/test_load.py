"""Load tests: a 60 s soak of the whole suite at 1 kHz, and two suites side by side.

The CI variant of bench/bench_soak.py (same machinery, the tests' ``ros`` and ``launch``
fixtures). It asserts correctness figures only, never time or rate: no safety-invariant
violation (the autouse safety_monitor, root namespace; /left and /right added in the second
test), every process alive, no sample beyond 24 V, RSS growth below a generous bound, and no
crosstalk between two namespaces. How many samples reach this process is a rate of a
CPU-starved observer, not a property of the suite (a fresh-clone run on a quiet 2-core machine
saw 29.9 % of the 1 kHz sensors missed here while the driver published 969.5 Hz): printed,
like every measured figure (``pytest -s`` shows them; a failing test shows them in its
report), and judged in bench/bench_soak.py.
"""
from __future__ import annotations

import pathlib
import sys

import pytest

BENCH = pathlib.Path(__file__).resolve().parents[2] / 'bench'
if str(BENCH) not in sys.path:
    sys.path.append(str(BENCH))

from bench_soak import SuiteSpec, report, run_soak  # noqa: E402

pytestmark = pytest.mark.system

SOAK_S = 60.0
CROSSTALK_S = 20.0
MAX_RSS_SLOPE_KB_PER_MIN = 20.0 * 1024.0


def test_soak_at_1khz_under_load(ros, launch):
    result = run_soak(ros, launch, [SuiteSpec('', 'serial', 1000.0, 'centred', 0.034)],
                      duration_s=SOAK_S)
    print(report(result))
    figures = result['suites'][0]
    sensors = figures['sensors']
    print(f'sensors lost: {sensors["lost"]} of {sensors["span"]} '
          f'({100.0 * sensors["lost_fraction"]:.2f} %)')
    assert all(figures['alive'].values()), f'a process exited: {figures["alive"]}'
    assert sensors['received'] > 0
    assert figures['over_voltage_samples'] == 0, figures['max_abs_voltage_v']
    for name, resources in figures['resources'].items():
        assert resources['rss_slope_kb_per_min'] < MAX_RSS_SLOPE_KB_PER_MIN, (name, resources)
    assert figures['load']['accepted'] > 0, figures['load']


def test_two_namespaces_without_crosstalk(ros, launch, safety_monitor):
    safety_monitor.watch('/left')
    safety_monitor.watch('/right')
    specs = [SuiteSpec('/left', 'sim', 1000.0, 'centred', 0.034, loaded=True),
             SuiteSpec('/right', 'sim', 1000.0, 'none', 0.06, loaded=False)]
    result = run_soak(ros, launch, specs, duration_s=CROSSTALK_S, warmup_s=3.0)
    print(report(result))
    for figures in result['suites']:
        assert all(figures['alive'].values()), f'a process exited: {figures["alive"]}'
        assert figures['over_voltage_samples'] == 0
    failed = [text for text, passed in result['crosstalk'] if not passed]
    assert result['crosstalk'] and not failed, failed
