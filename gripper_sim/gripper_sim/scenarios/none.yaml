# Nothing between the fingers: free motion between the end stops.
name: none
description: no object
object: null
initial_opening_m: null
