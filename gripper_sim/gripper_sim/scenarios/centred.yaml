# The default grasp: a 3 cm object bolted midway between the fingers (the report's zero-gravity
# target). Both fingers touch at an opening of 3 cm, at the face centres, with no tangential force.
name: centred
description: centred bolted 3 cm object, a proper grasp
object:
  width_m: 0.03
  centre_offset_m: 0.0
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
initial_opening_m: null   # fully open
