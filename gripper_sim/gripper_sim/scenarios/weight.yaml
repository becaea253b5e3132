# A centred 3 cm object of 0.5 kg under gravity, the gripper's tips pointing down, friction 0.4
# at each face: its weight (4.9 N) slides it out of any grasp below 6.1 N per finger
# (gripper_sim.slip).
name: weight
description: centred 3 cm object of 0.5 kg hanging on the faces, friction 0.4
object:
  width_m: 0.03
  centre_offset_m: 0.0
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
  friction_coefficient: 0.4
  mass_kg: 0.5
  face_load: {kind: weight}
initial_opening_m: null
