# A loose 3 cm object 5 mm towards finger 2: finger 2 touches first (at 4 cm) and pushes the
# object, against 1 N of fixture friction, until finger 1 touches; then the grasp is centred.
name: off_centre
description: loose 3 cm object 5 mm off centre, pushed by finger 2 until finger 1 touches
object:
  width_m: 0.03
  centre_offset_m: 0.005
  bolted: false
  sliding_force_n: 1.0
  contact_stiffness_n_per_m: 1.0e+6
initial_opening_m: null
