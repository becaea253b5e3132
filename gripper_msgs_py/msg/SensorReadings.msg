# One sample of the gripper's sensors, stamped at the moment of sampling (report §5.1).
# Published by gripper_driver on `sensors`.

std_msgs/Header header

# Sample counter of the backend; a gap means samples were lost on the link.
uint32 sequence

# Raw 10-bit potentiometer reading and the opening calibrated from it (eq. 5.47, in metres).
uint16 potentiometer_counts
float64 opening                 # m, distance between the finger faces
float64 opening_rate            # m/s, filtered derivative of the opening (positive = opening)

# Strain of gauges 1-8 in the report's order (1-4 finger 1, 5-8 finger 2), dimensionless,
# after the bridge calibration (eq. 5.48) and the per-gauge offset and gain.
float64[8] strain
float64[8] bridge_voltage       # V, the raw bridge outputs the strains were computed from

# Armature voltage applied to the motor now, after clamping and slew limiting.
float64 armature_voltage        # V

# When the last command the driver accepted was issued (its header stamp; its arrival if it
# had none): a non-zero voltage is applied at most command_timeout_s past it. Zero before the
# first command.
builtin_interfaces/Time command_stamp

# A sensor or link fault: the driver has zeroed the motor voltage and says why.
bool fault
string fault_reason
