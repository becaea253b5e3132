"""Calibration: eq. 5.47 and eq. 5.48 at the edges of the driver, in SI."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_driver.calibration import (
    Calibration,
    RateEstimator,
    RawSample,
)

DESCRIPTION = GripperDescription.default()


def test_potentiometer_eq_5_47_in_si():
    # opening [cm] = 6.9e-3 * reading + 0.38
    for counts in (0, 512, 1023):
        assert DESCRIPTION.potentiometer.opening_m(counts) == pytest.approx(
            (6.9e-3 * counts + 0.38) / 100.0)


def test_strain_eq_5_48_quarter_bridge():
    bridge = DESCRIPTION.bridge
    strain = 18e-6
    volts = bridge.voltage_from_strain(strain)
    assert volts == pytest.approx(strain * bridge.excitation_v * bridge.gauge_factor / 4.0)
    codes = bridge.codes_from_voltage(np.full(8, volts))
    calibration = Calibration(DESCRIPTION.potentiometer, bridge)
    sample = calibration.apply(RawSample(1, 0.0, 100, codes))
    assert sample.strain == pytest.approx(np.full(8, strain), abs=bridge.adc_step_v * 4 /
                                          (bridge.excitation_v * bridge.gauge_factor))


def test_per_gauge_offset_and_gain():
    bridge = DESCRIPTION.bridge
    codes = bridge.codes_from_voltage(np.full(8, bridge.voltage_from_strain(10e-6)))
    gains = np.linspace(0.9, 1.1, 8)
    offsets = np.full(8, 1e-6)
    calibration = Calibration(DESCRIPTION.potentiometer, bridge, offsets, gains)
    strain = calibration.apply(RawSample(1, 0.0, 100, codes)).strain
    assert strain == pytest.approx(gains * 10e-6 - offsets, rel=1e-3)


@pytest.mark.parametrize('field,values', [('strain_gain', [1.0] * 7),
                                          ('strain_offset', [float('nan')] * 8)])
def test_bad_corrections_are_refused(field, values):
    with pytest.raises(ValueError, match=field):
        Calibration(DESCRIPTION.potentiometer, DESCRIPTION.bridge, **{field: values})


def test_rate_estimator_follows_a_ramp():
    estimator = RateEstimator(time_constant_s=0.01)
    for k in range(500):
        rate = estimator.update(k * 0.002, 0.01 + 0.005 * k * 0.002)
    assert rate == pytest.approx(0.005, rel=1e-3)
