# A centred 3 cm object, friction 0.4 at each face, pulled along the faces (towards the tips)
# by a load that ramps at 1 N/s to 8 N from 20 s of simulated time: time to grasp it first.
# A 5 N grasp carries 0.4 x 10 N = 4 N; past that the object slides and falls out, unless
# the grip is raised (gripper_sim.slip).
name: pulled
description: centred 3 cm object, friction 0.4, pulled along the faces from 20 s (ramp to 8 N)
object:
  width_m: 0.03
  centre_offset_m: 0.0
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
  friction_coefficient: 0.4
  mass_kg: 0.1
  face_load: {kind: ramp, force_n: 8.0, rate_n_per_s: 1.0, start_s: 20.0}
initial_opening_m: null
