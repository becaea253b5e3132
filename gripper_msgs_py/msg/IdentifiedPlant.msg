# The plant identified from its own motion (gripper_control.identification), published by
# gripper_controller on `identified_plant` (reliable, transient local: the last one stays
# for late subscribers) when an identification ends, fitted or not.

std_msgs/Header header                # when the fit ended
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
