# Motion-cueing parameters (stewart_control.cueing.CUEING_PARAMS: the ranges and the
# meaning of each). Loadable by the cueing node (--ros-args --params-file
# config/cueing/default.yaml) and by stewart_control.cueing.load_params(). Units SI.
/**:
  ros__parameters:
    # washout: 'classical' (Reid and Nahon) or 'mpc' (model-predictive); one of classical, mpc
    algorithm: classical
    # rate of the cueing filters and of pose_command; [10, 1000] Hz
    rate_hz: 100.0
    # scale of the longitudinal cue (specific force); [0, 2]
    scale_x: 0.5
    # scale of the lateral cue; [0, 2]
    scale_y: 0.5
    # scale of the vertical cue; [0, 2]
    scale_z: 0.4
    # scale of the roll rate cue; [0, 2]
    scale_roll: 0.4
    # scale of the pitch rate cue; [0, 2]
    scale_pitch: 0.4
    # scale of the yaw rate cue; [0, 2]
    scale_yaw: 0.4
    # soft limit of each scaled specific-force cue (L tanh(x / L)); [0.1, 50] m/s^2
    limit_force_mps2: 4.0
    # soft limit of each scaled angular-velocity cue; [0.01, 10] rad/s
    limit_rate_radps: 0.6
    # natural frequency of the second-order translational high-pass; [0.01, 10] Hz
    hp_translation_hz: 0.4
    # its damping ratio; [0.3, 3]
    hp_translation_zeta: 1.0
    # corner of the extra first-order translational high-pass (0: none); [0, 10] Hz
    hp_translation_first_order_hz: 0.1
    # natural frequency of the second-order rotational high-pass; [0.01, 10] Hz
    hp_rotation_hz: 0.3
    # its damping ratio; [0.3, 3]
    hp_rotation_zeta: 1.0
    # natural frequency of the tilt-coordination low-pass; [0.01, 10] Hz
    tilt_lp_hz: 0.4
    # its damping ratio; [0.3, 3]
    tilt_lp_zeta: 1.0
    # tilt-coordination rate limit (below the rotation threshold, 2.6-3.6 deg/s); [0.1, 30]
    # deg/s
    tilt_rate_limit_dps: 2.0
    # largest tilt-coordination angle; [0, 30] deg
    tilt_max_deg: 12.0
    # the rider's head in the platform frame {p} (the point the cues are for); 3 values, each in
    # [-2, 2] m
    head_offset_m: [0.0, 0.0, 0.8]
    # margin inside each end of the leg stroke the poses keep; [0, 0.2] m
    workspace_margin_m: 0.02
    # fraction of the way to the stroke limit (less the margin) where the soft limit begins;
    # [0.1, 1]
    workspace_soft_start: 0.8
    # largest translational pose velocity; [0.01, 10] m/s
    max_velocity_mps: 0.8
    # largest translational pose acceleration; [0.1, 100] m/s^2
    max_acceleration_mps2: 10.0
    # largest angular pose velocity; [0.01, 10] rad/s
    max_angular_velocity_radps: 0.6
    # largest angular pose acceleration; [0.1, 100] rad/s^2
    max_angular_acceleration_radps2: 8.0
    # fade-in of the cues from home when motion is enabled; [0, 60] s
    fade_in_s: 2.0
    # fade-out to home when motion is disabled; [0, 60] s
    fade_out_s: 2.0
    # no vehicle motion this long: at rest; (0, 60] s
    input_timeout_s: 0.2
    # no vehicle motion this long: park; (0, 3600] s
    park_after_s: 2.0
    # vehicle specific-force components beyond this are clipped (a crash in the data); [1, 1000]
    # m/s^2
    max_specific_force_mps2: 50.0
    # vehicle angular-velocity components beyond this are clipped; [0.1, 100] rad/s
    max_angular_velocity_in_radps: 10.0
    # mpc: prediction horizon; [0.2, 10] s
    mpc_horizon_s: 1.5
    # mpc: steps of the horizon; [5, 200]
    mpc_steps: 30
    # mpc: weight of the displacement; [0, 1e+06] 1/m^2
    mpc_weight_position: 1.0
    # mpc: weight of the velocity; [0, 1e+06] s^2/m^2
    mpc_weight_velocity: 0.2
    # mpc: weight of the tilt angle; [0, 1e+06] 1/rad^2
    mpc_weight_tilt: 1.0
    # mpc: weight of the acceleration; [0, 1e+06] s^4/m^2
    mpc_weight_input: 0.01
    # mpc: ADMM iterations per step; [5, 1000]
    mpc_iterations: 60
