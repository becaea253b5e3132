"""The estimator node's pure helpers: message conversion and parameter -> configuration (no ROS
graph, no rclpy.init)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from gripper_common.stamps import stamp_s
from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections, gripper_strains
from gripper_estimation.estimator import ContactEstimator
from gripper_estimation.estimator_node import NODE_PARAMETERS, estimator_config
from gripper_estimation.messages import (
    empty_estimate,
    estimate_message,
    finger_wrench,
    invalid_estimate,
    sample_inputs,
    saturation_flags,
    wrench_messages,
)
from gripper_msgs.msg import ContactEstimate, SensorReadings

DESCRIPTION = GripperDescription.default()
DEFAULT_VALUES = {spec.name: spec.default for spec in NODE_PARAMETERS}


def test_defaults_build_a_config():
    config, reason = estimator_config(DEFAULT_VALUES)
    assert config is not None, reason
    assert config.method == 'model' and config.grasp.object_width_m is None


@pytest.mark.parametrize('change, words', [
    ({'method': 'bogus'}, ('method', 'bogus')),
    ({'contact_off_threshold_n': 2.0}, ('contact_off_threshold_n', 'contact_on_threshold_n')),
    ({'method': 'nn', 'model_file': '/nonexistent/net.npz'}, ('model_file',
                                                              '/nonexistent/net.npz')),
    ({'model_file': '/nonexistent/net.npz'}, ('/nonexistent/net.npz',)),
    ({'calibration_file': '/nonexistent/unit3.npz'}, ('calibration_file',
                                                      '/nonexistent/unit3.npz')),
])
def test_bad_values_refused_with_reason(change, words):
    config, reason = estimator_config({**DEFAULT_VALUES, **change})
    assert config is None
    for word in words:
        assert word in reason


def test_nn_with_shipped_default_model():
    config, reason = estimator_config({**DEFAULT_VALUES, 'method': 'nn'})
    assert config is not None, reason


def test_sample_inputs_and_saturation():
    message = SensorReadings(opening=math.nan)
    message.strain = [1e-6] * 8
    step = DESCRIPTION.bridge.adc_step_v
    _, code_max = DESCRIPTION.bridge.code_limits()
    voltage = [0.0] * 8
    voltage[4] = code_max * step
    message.bridge_voltage = voltage
    strain, opening_m, saturated = sample_inputs(message, DESCRIPTION.bridge)
    assert strain.shape == (8,) and opening_m is None
    assert saturated.tolist() == [False] * 4 + [True] + [False] * 3
    assert not saturation_flags(DESCRIPTION.bridge, [math.nan] * 8).any()


def test_result_to_messages():
    sections = BeamSections.from_params(DESCRIPTION.beam)
    force = np.array([2.0, 2.5, 14.0])
    strain = gripper_strains(sections, [force, force * [1, -1, 1]], [(0.001, 0.027), (0, 0.022)])
    core = ContactEstimator(None, DESCRIPTION)
    for k in range(20):
        result = core.update(0.002 * k, strain, 0.04)
    header = Header(stamp=TimeMsg(sec=12, nanosec=500_000_000), frame_id='gripper')
    message = estimate_message(result, header)
    assert stamp_s(message.header.stamp) == 12.5
    assert message.valid and message.grasp == ContactEstimate.IMPROPER
    assert message.fingers[0].force.z == pytest.approx(14.0, abs=0.01)
    assert message.fingers[1].force.y == pytest.approx(-message.fingers[0].force.y)

    wrenches = wrench_messages(result, header.stamp, ('f1', 'f2'))
    assert [w.header.frame_id for w in wrenches] == ['f1', 'f2']
    for finger, wrench in zip(result.fingers, wrenches, strict=True):
        x, y = finger.location_m
        fx, fy, fz = finger.force_n
        torque = wrench.wrench.torque
        assert (torque.x, torque.y, torque.z) == pytest.approx((y * fz, -x * fz, x * fy - y * fx))

    invalid = invalid_estimate(header, 'driver reports a sensor fault: x', 'model', message)
    assert not invalid.valid and invalid.grasp == message.grasp
    assert invalid.fingers[0].in_contact and math.isnan(invalid.holding_force)


def test_no_wrench_out_of_contact():
    core = ContactEstimator(None, DESCRIPTION)
    result = core.update(0.0, np.zeros(8))
    force, torque = finger_wrench(result.fingers[0])
    assert not force.any() and not torque.any()


def test_a_message_filled_in_place_equals_a_new_one_and_keeps_nothing_old():
    """The node fills one ContactEstimate and two WrenchStamped per sample: what it publishes
    must be what a new message would carry, with nothing left of the previous sample. Judged
    on the serialized bytes, what goes on the wire: NaN fields (the face load while no grasp
    is tracked) are never == themselves."""
    sections = BeamSections.from_params(DESCRIPTION.beam)
    force = np.array([1.0, 0.5, 9.0])
    strain = gripper_strains(sections, [force, force * [1, -1, 1]], [(0.0, 0.025), (0, 0.025)])
    core = ContactEstimator(None, DESCRIPTION)
    touching = [core.update(0.002 * k, strain, 0.04) for k in range(400)][-1]
    assert touching.slip.tracking, 'a settled grasp: the face load is tracked (finite)'
    free = ContactEstimator(None, DESCRIPTION).update(0.0, np.zeros(8), 0.06)
    first = Header(stamp=TimeMsg(sec=3), frame_id='gripper')
    later = Header(stamp=TimeMsg(sec=4, nanosec=7), frame_id='other')
    reused = estimate_message(touching, first, into=empty_estimate())
    wrenches = wrench_messages(touching, first.stamp, ('f1', 'f2'))
    assert reused.fingers[0].in_contact and reused.holding_force > 8.0
    for result in (free, touching):
        filled = estimate_message(result, later, into=reused)
        assert filled is reused
        assert serialize_message(filled) == serialize_message(estimate_message(result, later))
        assert wrench_messages(result, later.stamp, ('a', 'b'), into=wrenches) == \
            wrench_messages(result, later.stamp, ('a', 'b'))
