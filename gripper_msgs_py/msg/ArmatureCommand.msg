# Armature voltage requested by the controller, on `cmd/armature_voltage`.
# The driver refuses NaN and infinities, clamps to +/- max_voltage_v (at most 24 V),
# limits the slew rate, and zeroes the voltage if commands stop arriving.

std_msgs/Header header
float64 voltage                 # V, positive opens the gripper
