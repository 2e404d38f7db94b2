# Motion-cueing parameters (stewart_control.cueing.CUEING_PARAMS: the ranges and the
# meaning of each). Loadable by the cueing node (--ros-args --params-file
# config/cueing/default.yaml) and by stewart_control.cueing.load_params(). Units SI.
/**:
  ros__parameters:
    algorithm: classical                    # one of classical, mpc: washout: 'classical' (Reid and Nahon) or 'mpc' (model-predictive)
    rate_hz: 100.0                          # [10, 1000] Hz: rate of the cueing filters and of pose_command
    scale_x: 0.5                            # [0, 2]: scale of the longitudinal cue (specific force)
    scale_y: 0.5                            # [0, 2]: scale of the lateral cue
    scale_z: 0.4                            # [0, 2]: scale of the vertical cue
    scale_roll: 0.4                         # [0, 2]: scale of the roll rate cue
    scale_pitch: 0.4                        # [0, 2]: scale of the pitch rate cue
    scale_yaw: 0.4                          # [0, 2]: scale of the yaw rate cue
    limit_force_mps2: 4.0                   # [0.1, 50] m/s^2: soft limit of each scaled specific-force cue (L tanh(x / L))
    limit_rate_radps: 0.6                   # [0.01, 10] rad/s: soft limit of each scaled angular-velocity cue
    hp_translation_hz: 0.4                  # [0.01, 10] Hz: natural frequency of the second-order translational high-pass
    hp_translation_zeta: 1.0                # [0.3, 3]: its damping ratio
    hp_translation_first_order_hz: 0.1      # [0, 10] Hz: corner of the extra first-order translational high-pass (0: none)
    hp_rotation_hz: 0.3                     # [0.01, 10] Hz: natural frequency of the second-order rotational high-pass
    hp_rotation_zeta: 1.0                   # [0.3, 3]: its damping ratio
    tilt_lp_hz: 0.4                         # [0.01, 10] Hz: natural frequency of the tilt-coordination low-pass
    tilt_lp_zeta: 1.0                       # [0.3, 3]: its damping ratio
    tilt_rate_limit_dps: 3.0                # [0.1, 30] deg/s: tilt-coordination rate limit (keep it below the rotation threshold, about 3 deg/s)
    tilt_max_deg: 12.0                      # [0, 30] deg: largest tilt-coordination angle
    head_offset_m: [0.0, 0.0, 0.8]          # 3 values, each in [-2, 2] m: the rider's head in the platform frame {p} (the point the cues are for)
    workspace_margin_m: 0.02                # [0, 0.2] m: margin inside each end of the leg stroke the poses keep
    workspace_soft_start: 0.8               # [0.1, 1]: fraction of the way to the stroke limit (less the margin) where the soft limit begins
    max_velocity_mps: 0.5                   # [0.01, 10] m/s: largest translational pose velocity
    max_acceleration_mps2: 8.0              # [0.1, 100] m/s^2: largest translational pose acceleration
    max_angular_velocity_radps: 0.6         # [0.01, 10] rad/s: largest angular pose velocity
    max_angular_acceleration_radps2: 8.0    # [0.1, 100] rad/s^2: largest angular pose acceleration
    fade_in_s: 2.0                          # [0, 60] s: fade-in of the cues from home when motion is enabled
    fade_out_s: 2.0                         # [0, 60] s: fade-out to home when motion is disabled
    input_timeout_s: 0.2                    # (0, 60] s: no vehicle motion this long: at rest
    park_after_s: 2.0                       # (0, 3600] s: no vehicle motion this long: park
    max_specific_force_mps2: 50.0           # [1, 1000] m/s^2: vehicle specific-force components beyond this are clipped (a crash in the data)
    max_angular_velocity_in_radps: 10.0     # [0.1, 100] rad/s: vehicle angular-velocity components beyond this are clipped
    mpc_horizon_s: 1.5                      # [0.2, 10] s: mpc: prediction horizon
    mpc_steps: 30                           # [5, 200]: mpc: steps of the horizon
    mpc_weight_position: 4.0                # [0, 1e+06] 1/m^2: mpc: weight of the displacement
    mpc_weight_velocity: 1.0                # [0, 1e+06] s^2/m^2: mpc: weight of the velocity
    mpc_weight_tilt: 2.0                    # [0, 1e+06] 1/rad^2: mpc: weight of the tilt angle
    mpc_weight_input: 0.01                  # [0, 1e+06] s^4/m^2: mpc: weight of the acceleration
    mpc_iterations: 60                      # [5, 1000]: mpc: ADMM iterations per step
