# A centred bolted 3 cm object held tilted: each finger feels a tangential force proportional to
# its normal force (a friction-like 0.2 F_z along the beam, 0.1 F_z across it), in finger 1's
# frame; finger 2 sees (F_x, -F_y, F_z). An improper grasp (large F_x, F_y).
name: tilted
description: centred bolted 3 cm object, tilted (tangential forces 0.1 and 0.2 of F_z)
object:
  width_m: 0.03
  centre_offset_m: 0.0
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
  tangential_per_normal: [0.1, 0.2]
initial_opening_m: null
