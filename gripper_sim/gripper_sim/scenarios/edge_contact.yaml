# A centred bolted 3 cm object touching near the upper edge of both faces and off to one side:
# offsets (d_x, d_y - face centre) of (4 mm, 12 mm) on a 12.5 mm x 30 mm face. Improper grasp.
name: edge_contact
description: centred bolted 3 cm object touching near the faces' upper edge
object:
  width_m: 0.03
  centre_offset_m: 0.0
  bolted: true
  contact_stiffness_n_per_m: 1.0e+6
  contact_offset_m: [[0.004, 0.012], [0.004, 0.012]]
initial_opening_m: null
