# The planning simulator's default parameter file in Autoware's layout, key for key and value for
# value as autowarefoundation/autoware.universe has it at commit
# b8ce82e3759e50f780a0941ca8698ff52aa57b97
# (simulator/autoware_simple_planning_simulator/param/simple_planning_simulator_default.param.yaml,
# Apache License 2.0); the comments are ev_plant's. autoware_interface must take it unchanged.
/**:
  ros__parameters:
    simulated_frame_id: "base_link"
    origin_frame_id: "map"
    vehicle_model_type: "DELAY_STEER_ACC_GEARED"
    initialize_source: "INITIAL_POSE_TOPIC"
    timer_sampling_time_ms: 25
    add_measurement_noise: False
    vel_lim: 30.0
    vel_rate_lim: 30.0
    steer_lim: 0.6
    steer_rate_lim: 6.28
    acc_time_delay: 0.1
    acc_time_constant: 0.1
    steer_time_delay: 0.1
    steer_time_constant: 0.1
    steer_dead_band: 0.0
    x_stddev: 0.0001
    y_stddev: 0.0001
    enable_road_slope_simulation: true
