# Default platform preset `ubc_1997`: a reconstruction of the platform of Li and Salcudean (1997).
# Every value, its source (paper / datasheet-typical / derived / chosen) and the arithmetic that
# checks it: docs/preset.md (values in sections 2 and 3, checks in 4 and 5, the revision of issue
# 12 in section 7: the valve's null region, the leg mass split, V_u; the plant's optional parts,
# all off here, in section 7.5).
# Units are SI. Loadable by the nodes with `--ros-args --params-file config/ubc_1997.yaml`.
/**:
  ros__parameters:
    preset_name: ubc_1997

    geometry:
      # Joint circles R_b = 1.00 m, R_p = 0.55 m; pairs split +/-10 deg about 0/120/240 deg (base)
      # and 60/180/300 deg (platform): the crossed 6-6 layout of docs/preset.md section 3.2.
      base_joint_x_m: [0.984807753012, -0.342020143326, -0.642787609687, -0.642787609687, -0.342020143326, 0.984807753012]
      base_joint_y_m: [0.173648177667, 0.939692620786, 0.766044443119, -0.766044443119, -0.939692620786, -0.173648177667]
      base_joint_z_m: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      platform_joint_x_m: [0.353533185328, 0.188111078829, -0.541644264157, -0.541644264157, 0.188111078829, 0.353533185328]
      platform_joint_y_m: [0.421324443715, 0.516830941432, 0.095506497717, -0.095506497717, -0.516830941432, -0.421324443715]
      platform_joint_z_m: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      leg_min_length_m: 0.95        # chosen: stroke 0.60 m + 0.35 m of caps, gland, joints
      leg_max_length_m: 1.55        # chosen
      home_pose: [0.0, 0.0, -1.0501, 0.0, 0.0, 0.0]   # h0 = 1.0501 m: legs at mid-stroke 1.250 m

    platform:
      mass_kg: 140.0                # paper
      inertia_kgm2: [30.0, 30.0, 35.0, 0.0, 0.0, 0.0]   # chosen: Ixx Iyy Izz Ixy Ixz Iyz about CoM
      com_m: [0.0, 0.0, 0.0]        # chosen: on the z axis, at the joint plane
      gravity_mps2: 9.81

    leg:
      # paper: 15 kg per leg; split derived from the geometry (docs/preset.md 7.2): steel rod
      # 25.4 mm x 0.75 m (2.983 kg) + piston (0.149 kg) + eye (0.30 kg, chosen) = 3.432 kg.
      cylinder_mass_kg: 11.568      # derived: 15 kg less the rod side
      cylinder_com_m: 0.30          # chosen: valve and manifold at the base end
      cylinder_inertia_kgm2: 0.542  # derived: 11.568 kg tube of 0.75 m, m L^2 / 12
      rod_mass_kg: 3.432            # derived
      rod_com_m: 0.3596             # derived, from the platform joint
      rod_inertia_kgm2: 0.1962      # derived, about its CoM

    actuator:
      bore_diameter_m: 0.0381       # chosen: 1.5 in, A = 1.1401e-3 m^2
      rod_diameter_m: 0.0254        # chosen: 1.0 in, a = 6.334e-4 m^2 (a/A = 0.556)
      dead_volume_m3: 5.0e-5        # chosen: port + manifold passage, valve on the cylinder
      viscous_friction_nspm: 2000.0 # chosen: 400 N at 0.2 m/s, ~10 % of force capacity
      coulomb_friction_n: 0.0       # Coulomb/Stribeck friction off by default
      stribeck_velocity_mps: 0.01
      stribeck_ratio: 1.0
      end_stop_stiffness_npm: 5.0e+7   # chosen: stiff stop, acts only in contact
      end_stop_damping_nspm: 2.0e+4    # chosen: damps only while closing

    supply:
      supply_pressure_pa: 6.895e+6   # chosen: 1000 psi
      tank_pressure_pa: 0.0

    fluid:
      density_kgpm3: 870.0          # chosen: ISO VG 32-46 mineral oil
      bulk_modulus_pa: 0.7e+9        # chosen: effective, with entrained air and line compliance
      laminar_pressure_pa: 2.0e+5    # chosen: orifice laminar regularisation, 3 % of P_s
      pressure_floor_pa: 1.0e+4      # chosen: blind-end pressure floor (cavitation)
      uncompressed_volume: true      # paper: eq. 20/24 divide by V_u = V / (1 - P_c / beta)

    valve:
      # Moog 760/G761-class two-stage servovalve, 15 gpm at 1000 psi drop, used three-way.
      discharge_coefficient: 0.61
      port_width_m: 0.03485         # derived from the rated flow at X_max
      spool_max_m: 5.0e-4           # chosen: X_max = 0.5 mm
      # null region (docs/preset.md 7.1): lap plus laminar leakage across the radial clearance,
      # derived from datasheet-typical 0.6 L/min null leakage and 50 % of P_s per 1 % pressure gain
      underlap_m: 5.95e-7           # derived
      leakage_conductance_m3pspa: 2.577e-12   # derived
      natural_frequency_hz: 70.0    # chosen: omega_e = 2 pi 70 = 440 rad/s
      damping_ratio: 0.7
      dac_bits: 12
      dac_full_scale_v: 10.0        # +/-10 V <-> +/- rated current <-> X_v = +/- X_max

    control:
      sample_period_s: 0.001        # chosen: 1 kHz
      delay_samples: 1              # one sample of computation delay
      # derived with the outside-lap K_q = 1.853 m^2/s, the flow gain the model has at the
      # paper's amplitudes (spool 20-100 um: within 3-6 %; docs/preset.md 7.3): K_v = K_p K_q
      kp_p_only_per_m2: 10.8        # derived: K_v = 20 1/s (usable)
      kp_pressure_feedback_per_m2: 21.6   # derived: K_v = 40 1/s, 8.9 Hz vertical bandwidth
