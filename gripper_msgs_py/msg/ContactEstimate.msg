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
