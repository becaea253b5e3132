# Contact force, contact location and grasp quality estimated from the eight strain gauges,
# published by contact_estimator on `contact`.

uint8 NO_CONTACT = 0
uint8 ONE_FINGER = 1
uint8 PROPER = 2
uint8 IMPROPER = 3

std_msgs/Header header                # stamp of the sensor sample this estimate is from

FingerContact[2] fingers
float64 holding_force                 # N, mean normal force of the fingers in contact (eq. 4.45)
float64 holding_force_stddev          # N

uint8 grasp                           # one of the constants above
string grasp_detail                   # what a person can act on, e.g. "finger 2 contact 4 mm from the top edge"

string method                         # model, decoupled or nn

# False when the readings cannot be trusted (NaN, saturated or stuck gauge); the reason says which.
bool valid
string invalid_reason
float64 residual                      # normalised fit residual (about 1 = explained by gauge noise)

# Slip (gripper_estimation.face_load). Once a grasp has settled its contact points are locked;
# from then on a load along the faces reads as one: face_load counts from that moment (a load
# already there reads as none). NaN (and slip false) while no grasp is tracked.
float64 face_load                     # N, outside load along the faces carried by both fingers (+ towards the tips)
float64 face_load_stddev              # N, gauge noise and the zero drift since the lock
float64 friction_use                  # |face_load| / (sum of the normal forces): the least friction coefficient that holds it
bool slip                             # slipping, or about to: friction_use above the estimator's warning level
float64 slip_probability              # 0-1: how sure the estimator is that friction_use is above that level
