# A 3 cm object bolted 5 mm towards finger 2: finger 2 touches at 4 cm and, the object being
# fixed, the coupled fingers can close no further; finger 1 stays 1 cm short. Contact on one
# finger only, an improper grasp (report Fig. 2B).
name: one_finger
description: bolted 3 cm object 5 mm off centre, only finger 2 can reach it
object:
  width_m: 0.03
  centre_offset_m: 0.005
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
initial_opening_m: null
