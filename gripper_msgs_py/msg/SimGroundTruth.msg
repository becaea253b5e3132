# The simulator's true state, published by gripper_driver on `sim/ground_truth` in sim mode.
# For tests and benchmarks; a real gripper has no such topic.

std_msgs/Header header

float64 opening                       # m
float64 opening_rate                  # m/s
float64 armature_current              # A
float64 armature_voltage              # V, what the plant was given
FingerContact[2] fingers              # true force and location per finger, finger frames
float64[8] strain                     # noiseless strains of gauges 1-8
string scenario
