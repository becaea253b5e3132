# State of the hybrid force/position controller, published by gripper_controller on `state`.

uint8 IDLE = 0
uint8 POSITIONING = 1
uint8 APPROACHING = 2
uint8 FORCE_CONTROL = 3
uint8 HOLDING = 4
uint8 STOPPED_ON_CONTACT = 5
uint8 FAULT = 6
uint8 IDENTIFYING = 7               # running the identification's excitation (fingers free)

std_msgs/Header header

uint8 mode
float64 opening                       # m, measured
float64 opening_rate                  # m/s, measured
float64 target_opening                # m, NaN when no opening target is active
float64 holding_force                 # N, measured (eq. 4.45)
float64 target_force                  # N, NaN when no force target is active
float64 armature_voltage              # V, last commanded
bool at_target
bool stalled
string detail                         # why the controller is in this mode

# Slip reflex (gripper_control.slip_reflex): armed for this grasp (set_force's slip_reflex or
# the parameter slip_reflex.enabled), how many times it raised the target force, and the
# estimator's latest slip verdict as the controller saw it.
bool slip_reflex
uint32 slip_reflex_steps
bool slipping
