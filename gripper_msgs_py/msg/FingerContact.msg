# The contact on one finger as an equivalent point force (report §4.1), in the finger's frame:
# z is normal to the face, pointing from the face into the object (z component = holding force);
# y runs along the beam, from the face centre towards the tip; x completes a right-handed frame.
# The location is on the face, (0, 0) = face centre.

bool in_contact
geometry_msgs/Vector3 force           # N
geometry_msgs/Point location          # m, z is always 0 (on the face)

# One standard deviation of the estimate, from the gauge noise model.
geometry_msgs/Vector3 force_stddev    # N
geometry_msgs/Point location_stddev   # m

# Which parts of the estimate the gauges determine: with one finger in contact only the
# holding force is known; with a tiny force the location is not observable.
bool tangential_valid
bool location_valid
