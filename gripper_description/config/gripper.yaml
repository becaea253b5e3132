# The one description of the gripper: the constants of ../shared/SPEC.md (report Tables 1 and 3,
# eqs 5.47-5.48), in SI. Every node declares its parameters from this file (name, default,
# range, description); a ROS params file (--ros-args --params-file) overrides the values.
#
# Format: group -> parameter -> {value, min, max, description}. The ROS parameter name is
# "<group>.<parameter>" (e.g. motor.armature_resistance_ohm). Units are in the names.

motor:
  armature_resistance_ohm: {value: 25.2, min: 0.1, max: 1000.0, description: "R_a, armature resistance (Table 1)"}
  armature_inductance_h: {value: 7.2e-3, min: 0.0, max: 1.0, description: "L_a, armature inductance (Table 1)"}
  torque_constant_nm_per_a: {value: 0.4141, min: 1.0e-3, max: 100.0, description: "k_i, torque constant at the gearbox output (Table 1)"}
  back_emf_constant_v_s_per_rad: {value: 0.6901, min: 1.0e-3, max: 100.0, description: "k_b, back-emf constant at the gearbox output (Table 1)"}
  rotor_inertia_kg_m2: {value: 2.9e-4, min: 1.0e-9, max: 1.0, description: "J_m, rotor inertia referred to the output shaft (Table 1)"}
  max_voltage_v: {value: 24.0, min: 0.0, max: 24.0, description: "U, largest armature voltage magnitude the motor may see (report: |e_a| <= 24 V)"}

transmission:
  screw_lead_m: {value: 1.6e-3, min: 1.0e-5, max: 0.1, description: "l, acme screw lead (Table 1)"}
  screw_efficiency: {value: 0.4, min: 0.01, max: 1.0, description: "mu, screw efficiency (Table 1)"}
  rack_pinion_efficiency: {value: 0.7, min: 0.01, max: 1.0, description: "rho, rack-and-pinion efficiency (Table 1)"}
  moving_mass_kg: {value: 1.14, min: 0.0, max: 100.0, description: "m, mass of the moving finger parts (Table 1)"}

stroke:
  min_opening_m: {value: 0.0038, min: 0.0, max: 0.2, description: "closed end stop; eq. 5.47 at 0 counts"}
  max_opening_m: {value: 0.074387, min: 0.0, max: 0.2, description: "open end stop; eq. 5.47 at 1023 counts (7.44 cm)"}

beam:
  width_m: {value: 0.0125, min: 1.0e-4, max: 0.1, description: "a, finger beam width (Table 3)"}
  depth_m: {value: 0.015, min: 1.0e-4, max: 0.1, description: "b, finger beam depth (Table 3)"}
  gauge_spacing_12_m: {value: 0.018, min: 1.0e-4, max: 0.1, description: "d12, gauge 1 to gauge 2 along the beam (Table 3)"}
  gauge_spacing_13_m: {value: 0.009, min: 0.0, max: 0.1, description: "d13, gauge 1 to gauge 3 along the beam (Table 3)"}
  gauge_spacing_14_m: {value: 0.003, min: 0.0, max: 0.1, description: "d14, gauge 1 to gauge 4 along the beam (Table 3)"}
  contact_plane_offset_m: {value: 0.025, min: 0.0, max: 0.1, description: "d_z, fixed offset of the contact plane (Table 3)"}
  youngs_modulus_pa: {value: 71.7e+9, min: 1.0e+6, max: 1.0e+12, description: "E, aluminium (Table 3, 10.4e6 psi)"}
  shear_modulus_pa: {value: 27.1e+9, min: 1.0e+6, max: 1.0e+12, description: "G, aluminium (Table 3, 3.93e6 psi)"}
  poisson_ratio: {value: 0.32, min: 0.0, max: 0.5, description: "nu, Poisson's ratio (Table 3)"}
  face_length_m: {value: 0.03, min: 1.0e-3, max: 0.2, description: "length of the finger face along the beam (y), centred on the face centre"}
  face_width_m: {value: 0.0125, min: 1.0e-3, max: 0.2, description: "width of the finger face (x), centred on the face centre"}
  face_centre_y_m: {value: 0.025, min: 0.0, max: 0.2, description: "d_y of the face centre, from the lower front gauge along the beam"}

potentiometer:
  counts_max: {value: 1023, min: 1, max: 65535, description: "full-scale count of the potentiometer A/D (10 bit)"}
  metres_per_count: {value: 6.9e-5, min: 1.0e-9, max: 1.0, description: "slope of eq. 5.47 (6.9e-3 cm per count) in m"}
  offset_m: {value: 0.0038, min: -1.0, max: 1.0, description: "intercept of eq. 5.47 (0.38 cm) in m"}

bridge:
  excitation_v: {value: 10.0, min: 0.1, max: 50.0, description: "V, Wheatstone bridge excitation (eq. 5.48)"}
  gauge_factor: {value: 2.1, min: 0.1, max: 10.0, description: "GF of the strain gauges (eq. 5.48)"}
  amplifier_gain: {value: 1000.0, min: 1.0, max: 1.0e+6, description: "gain between the bridge output and the A/D input"}
  adc_range_v: {value: 10.0, min: 0.1, max: 100.0, description: "A/D input span, +/- this voltage"}
  adc_bits: {value: 16, min: 8, max: 24, description: "A/D resolution of the strain channels"}
