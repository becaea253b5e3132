# ROS parameters of the suite's nodes (``--ros-args --params-file``; ``gripper up --params``).
# The gripper's physical constants live in config/gripper.yaml (every node declares them);
# override any of them here under the same names, e.g. ``motor.max_voltage_v: 20.0``.
/**:
  ros__parameters:
    motor.max_voltage_v: 24.0

/**/gripper_driver:
  ros__parameters:
    rate_hz: 500.0
    command_timeout_s: 0.2
    slew_rate_v_per_s: 6000.0

/**/contact_estimator:
  ros__parameters:
    method: model
    slip_friction_coefficient: 0.3     # the least friction of the objects held: slip warned at 0.7 of it

/**/gripper_controller:
  ros__parameters:
    max_force_n: 40.0
    low_force_n: 5.0
    medium_force_n: 12.0
    high_force_n: 25.0
    slip_reflex.enabled: false         # set_force requests that leave the reflex to the parameter
