# The plant identified from its own motion (gripper_control.identification), published by
# gripper_controller on `identified_plant` (reliable, transient local: the last one stays
# for late subscribers) when an identification ends, fitted or not: `identify` (the fingers
# free: c1 to the potentiometer) or `identify_blocked` (on a held object: the blocked_*
# fields). Each message carries the other kind's last result too (NaN: none yet).

std_msgs/Header header                # when the fit ended
bool blocked                          # this message ends identify_blocked, not identify
bool success                          # false: refused record, stopped excitation; see message
string message
uint32 samples                        # samples of the record

float64 c1                            # m/(V s^2), eq. 2.16
float64 c1_stddev
float64 c2                            # 1/s, effective (back EMF and viscous friction)
float64 c2_stddev
float64 friction_voltage              # V, Coulomb friction as the voltage it takes
float64 friction_voltage_stddev
float64 backlash                      # m, of the opening
float64 backlash_stddev
float64 residual_rms                  # m, the fit's residual on the potentiometer

float64 nominal_c1                    # the description's, for comparison
float64 nominal_c2
bool applied                          # the controller now uses c1 and c2

# The frequency response over the excitation's square-wave sweep (report Fig. 1): the opening
# per volt at each sweep frequency's fundamental; phase in degrees (0 to -360).
float64[] sweep_frequency             # Hz
float64[] sweep_gain                  # m/V, measured
float64[] sweep_phase                 # deg
float64[] sweep_model_gain            # m/V, the identified model run on the same voltages
float64[] sweep_model_phase
float64[] sweep_nominal_gain          # m/V, the description's linear c1 / (s (s + c2))
float64[] sweep_nominal_phase

# The potentiometer's line (eq. 5.47) checked against the two end stops (the description's
# stroke): the raw counts read at each stop, the line through them, the description's line.
bool potentiometer_checked            # both stops read
string potentiometer_message          # what was read, or why a stop was not
float64 closed_stop_counts            # NaN when not read
float64 closed_stop_counts_stddev
float64 open_stop_counts
float64 open_stop_counts_stddev
float64 metres_per_count              # m per count, the line through the stops
float64 metres_per_count_stddev
float64 potentiometer_offset          # m, opening at 0 counts
float64 potentiometer_offset_stddev
float64 nominal_metres_per_count      # the description's line
float64 nominal_potentiometer_offset
float64 closed_stop_error             # m, the description's line at the closed stop minus the stop
float64 open_stop_error               # m, the same at the open stop

# The blocked force per volt G_b (eq. 2.15 at s = 0; the force regulator's gain), from a
# closing-voltage ramp on a held rigid object (gripper_control.blocked_gain).
float64 blocked_force_per_volt        # N/V, the slope of the held force on the voltage
float64 blocked_force_per_volt_stddev
float64 blocked_friction_voltage      # V, the intercept: the friction plus the ramp's creep
float64 blocked_friction_voltage_stddev
float64 blocked_residual_rms          # N
uint32 blocked_samples
float64 nominal_blocked_force_per_volt
bool blocked_applied                  # the force regulator now uses blocked_force_per_volt
string blocked_message
